"""The receiver's pipeline: stage configs, derived values resolved once, registered detectors."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from npulse.host.receiver import Receiver, ReceiverConfig
from npulse.host.receiver.detect import GridDetector, register_detector
from npulse.host.receiver.pulses import BLOCK_PX, NSTATE, S_GOOD, PulseParams
from npulse.host.receiver.receiver import ReceiverError
from npulse.protocol import messages
from npulse.protocol.decoder import DecodedMessage
from npulse.protocol.generated import Paper90Codec
from npulse.protocol.timeline import build_timeline

from receiver_synth import render

CB = Paper90Codec.codebook()
POS = [(400, 300), (480, 300), (400, 380), (470, 390)]


def _scene():
    trs = [messages.mode1_value(CB, "gyroscope", "x", 0.258), messages.mode3_ids(CB)]
    return render(build_timeline(CB, trs).edges, POS, seed=5)


def _run(cfg):
    rx = Receiver(CB, cfg)
    return rx.feed(_scene()) + rx.flush(), rx


def test_stage_slices_follow_the_flat_config():
    cfg = ReceiverConfig(track_timeout_us=7, gate_px=3.0, burst_us=123, min_agree=3, detect_window_us=30_000)
    assert cfg.track.timeout_us == 7 and cfg.track.gate_px == 3.0
    assert cfg.pulses.burst_us == 123 and cfg.vote.min_agree == 3 and cfg.detect.window_us == 30_000
    with pytest.raises(Exception):
        cfg.track.gate_px = 1.0  # frozen


def test_resolve_rules():
    link = CB.link
    r = ReceiverConfig().resolve(link)
    short = min(link.t_on, link.t_off)
    assert r.highpass_us == int(1.5 * short) and r.highpass_min_us == int(0.5 * short)
    assert r.guard_us == int(0.3 * short) and r.good_us == int(0.25 * link.t_on)
    assert r.n_hist == 4 and r.hold_us == 10_000 and r.link.jitter_tolerance == 0.45
    assert ReceiverConfig(scheme="ascii").resolve(link).highpass_us == int(1.5 * link.t_p)
    assert ReceiverConfig(highpass_us=999, guard_us=7).resolve(link).highpass_us == 999


def test_kernel_parameter_record_is_named():
    prm = PulseParams(1280, 400, 2, 8, 1000, 2000, 300, 250)
    assert prm.coarse_w == -(-1280 // BLOCK_PX)
    assert prm.kernel_params().tolist() == [1280, prm.coarse_w, 400, 2, 8, 1000, 2000, 300, 250, 0, 0, 0, 0, 0, 0]
    dark = PulseParams(1280, 400, 2, 8, 1000, 2000, 300, 250, (1000, 11000, 31000, 101000), 900, True)
    assert dark.kernel_params().tolist()[9:] == [1, 1000, 11000, 31000, 101000, 900]  # the dark rule (pulses.py)
    assert S_GOOD < NSTATE


def test_receiver_does_not_import_the_learned_detector():
    code = "import sys, npulse.host.receiver; assert 'npulse.host.learn' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_registered_detector_is_used():
    calls = []

    class Counting(GridDetector):
        def detect(self, hist, cells, window_events=None):
            calls.append(1)
            return super().detect(hist, cells, window_events)

    register_detector("counting-grid", lambda cfg, w, h: Counting(cfg))
    msgs, _ = _run(ReceiverConfig(detector="counting-grid"))
    ref, _ = _run(ReceiverConfig())
    assert calls and [m.to_dict() for m in msgs] == [m.to_dict() for m in ref]


def test_unknown_detector_names_the_known_ones():
    with pytest.raises(ReceiverError, match="grid"):
        Receiver(CB, ReceiverConfig(detector="no-such"))


def test_messages_carry_their_decoded_form():
    msgs, _ = _run(ReceiverConfig())
    led = [m for m in msgs if m.kind == "led"]
    voted = [m for m in msgs if m.kind == "voted"]
    assert led and voted
    for m in led + voted:
        assert isinstance(m.decoded, DecodedMessage)
        assert m.decoded.symbols == m.symbols and m.decoded.leds == m.tracks
    assert "decoded" not in led[0].to_dict()
