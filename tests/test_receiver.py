"""Receiver: decode of rendered LED events, chunking invariance, latency, and bad input."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from npulse.host.events.dtype import EVENT_DTYPE
from npulse.host.receiver import Receiver, ReceiverConfig
from npulse.protocol import messages
from npulse.protocol.generated import Paper90Codec
from npulse.protocol.timeline import build_timeline

from receiver_synth import render

CB = Paper90Codec.codebook()
POS = [(400, 300), (480, 300), (400, 380), (470, 390)]


def _scene(seed=1, **kw):
    trs = [messages.mode1_value(CB, "gyroscope", "x", 0.258),
           messages.mode2_values(CB, "accelerometer", (0.12, -9.81, 0.53)),
           messages.mode3_ids(CB), messages.offline(CB, ["Low battery"])]
    tl = build_timeline(CB, trs)
    return trs, tl, render(tl.edges, POS, seed=seed, **kw)


def _run(ev, chunks=None, cfg=None):
    rx = Receiver(CB, cfg or ReceiverConfig())
    out = []
    if chunks is None:
        out += rx.feed(ev)
    else:
        for part in np.split(ev, chunks):
            out += rx.feed(part)
    return out + rx.flush(), rx


def _summary(msgs):
    return [(m.kind, m.track, m.status, m.symbols, m.copies, m.agree, m.t_us) for m in msgs]


@pytest.fixture(scope="module")
def scene():
    return _scene()


def test_all_messages_decoded(scene):
    trs, tl, ev = scene
    msgs, rx = _run(ev)
    per_led = [m for m in msgs if m.kind == "led"]
    assert all(m.status == "ok" and m.agree == 3 for m in per_led)
    sent = sorted(names for tr in trs for names in tr.per_led if names)
    assert sorted(m.symbols for m in per_led) == sent
    voted = [m for m in msgs if m.kind == "voted"]
    assert [v.content.describe() for v in voted] == ["gyroscope x = 0.258", "Low battery"]
    ids = {m.track: m.content.led_id for m in per_led if m.content.kind == "led_id"}
    nearest = {m.track: int(np.argmin([np.hypot(m.position[0] - x, m.position[1] - y) for x, y in POS])) + 1
               for m in per_led if m.content.kind == "led_id"}
    assert ids == nearest  # mode 3 identifies each track by its LED ID


def test_latency_within_G_plus_2ms(scene):
    _, _, ev = scene
    msgs, _ = _run(ev)
    lat = [m.t_us - m.end_us for m in msgs if m.kind == "led"]
    assert max(lat) <= CB.link.G + 2000


@settings(max_examples=15, deadline=None)
@given(st.lists(st.integers(1, 72_000), min_size=1, max_size=8, unique=True))
def test_chunked_equals_whole(scene, cuts):
    _, _, ev = scene
    whole, _ = _run(ev)
    chunked, _ = _run(ev, sorted(c for c in cuts if c < ev.size))
    assert _summary(chunked) == _summary(whole)


def test_no_events():
    msgs, rx = _run(np.zeros(0, dtype=EVENT_DTYPE))
    assert msgs == [] and rx.stats["events"] == 0


def test_leds_outside_view(scene):
    _, _, ev = scene
    shifted = ev.copy()
    shifted["x"] = shifted["x"].astype(np.int64) + 1200  # 3 of the 4 LEDs beyond x = 1279
    msgs, rx = _run(shifted)
    assert rx.stats["out_of_view"] > 0 and any("outside" in w for w in rx.warnings)


def test_more_clusters_than_P():
    trs = [messages.mode3_ids(CB)]
    tl = build_timeline(CB, trs)
    flicker = np.arange(0, tl.end_us, 1000, dtype=np.int64)  # a fifth source blinking at 500 Hz
    ev = render(list(tl.edges) + [flicker], POS + [(900, 500)], seed=2)
    msgs, rx = _run(ev)
    assert rx.stats["clusters_over_P"] > 0
    ok = sorted(m.content.led_id for m in msgs if m.status == "ok" and m.content.kind == "led_id")
    assert ok == [1, 2, 3, 4]
    assert any(m.status != "ok" for m in msgs)  # the intruder is reported, not silently dropped


def test_led_occluded_mid_message():
    tr = messages.mode1_value(CB, "gyroscope", "y", -1.5)
    tl = build_timeline(CB, [tr])
    ev = render(tl.edges, POS, seed=3)
    near0 = (np.abs(ev["x"].astype(int) - 400) <= 3) & (np.abs(ev["y"].astype(int) - 300) <= 3)
    hidden = near0 & (ev["t"] > 50_000)  # LED 1 vanishes 50 ms into the first copy, for good
    msgs, rx = _run(ev[~hidden])
    led0 = [m for m in msgs if m.kind == "led" and m.position and abs(m.position[0] - 400) < 5 and abs(m.position[1] - 300) < 5]
    assert led0 and all(m.status != "ok" for m in led0)
    voted = [m for m in msgs if m.kind == "voted"]
    assert voted and voted[0].content.value == -1.5


def test_out_of_order_events_are_reported(scene):
    _, _, ev = scene
    swapped = ev.copy()
    swapped[100:200] = swapped[100:200][::-1]
    msgs, rx = _run(swapped)
    assert rx.stats["unsorted_chunks"] >= 1 and any("order" in w for w in rx.warnings)
    late, rx2 = _run(ev, chunks=[40_000])
    rx3 = Receiver(CB)
    rx3.feed(ev[40_000:])
    rx3.feed(ev[:10])  # events from before what was processed: late
    assert rx3.stats["late_events"] == 10


def test_dbscan_detector_agrees(scene):
    _, _, ev = scene
    grid, _ = _run(ev)
    db, _ = _run(ev, cfg=ReceiverConfig(detector="dbscan"))
    assert sorted(m.symbols for m in db if m.kind == "led" and m.status == "ok") == \
        sorted(m.symbols for m in grid if m.kind == "led" and m.status == "ok")


def test_bad_dtype():
    with pytest.raises(Exception, match="dtype"):
        Receiver(CB).feed(np.zeros(3, dtype=[("x", "i4")]))
