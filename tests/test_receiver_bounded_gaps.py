"""Bounded gaps in the streaming receiver (SPEC.md Sect. 5, issue 13; host/receiver/stream_decode.py):
with the checked codebook, a copy whose leading or trailing dark fits no copy-boundary class is not
ok, and a first copy with too little observed dark before it is incomplete."""

from __future__ import annotations

import numpy as np

from npulse.host.receiver import Receiver, ReceiverConfig
from npulse.host.receiver.stream_decode import StreamDecoder
from npulse.protocol import messages
from npulse.protocol.codebook import load_codebook
from npulse.protocol.timeline import build_timeline

from protocol_fixtures import ROOT
from receiver_synth import render

CB = load_codebook(ROOT / "codebooks" / "paper-90-checked.yaml")
L = CB.link
LED = (400, 300)


def _edges(start_us: int) -> tuple[tuple[str, ...], np.ndarray]:
    tr = messages.mode2_values(CB, "accelerometer", (0.12, -9.81, 0.53), start_us=start_us)
    return tr.per_led[0], build_timeline(CB, [tr]).edges[0]


def _pulse(t: int) -> np.ndarray:
    return np.array([t, t + L.t_on], dtype=np.int64)


def _decode(edges: np.ndarray):
    ev = render([edges], [LED], seed=3)
    rx = Receiver(CB, ReceiverConfig())
    msgs = rx.feed(ev) + rx.flush()
    return [m for m in msgs if m.kind == "led" and m.position is not None
            and np.hypot(m.position[0] - LED[0], m.position[1] - LED[1]) < 3]


def _value(msgs, want):
    return [(m.status, m.copies) for m in msgs if m.symbols == want]


def _stream(edges: np.ndarray, start_us: int | None = None, step_us: int = 5_000):
    """Feed ``edges`` to a StreamDecoder step by step (as the receiver does); every decode's output."""
    dec = StreamDecoder(CB, "dynamic", start_us=start_us)
    out = []
    t = (int(edges[0]) // step_us) * step_us
    i = 0
    while i < edges.size or dec.pending:
        t += step_us
        j = int(np.searchsorted(edges, t, side="left"))
        if j > i:
            dec.add(edges[i:j])
            i = j
        out += dec.poll(t, final=i >= edges.size and t > int(edges[-1]) + 200_000)
    return out


def _statuses(out, want):
    return [[c.status for c in copies] for m, copies in out if m.symbols == want]


def test_clean_transmission_all_copies_ok():
    want, e = _edges(300_000)
    assert _statuses(_stream(e, start_us=0), want) == [["ok", "ok", "ok"]]
    assert _value(_decode(e), want) == [("ok", 3)]


def test_trailing_dark_between_the_classes_rejects_the_last_copy():
    """A stray pulse 23 ms after copy 3 (above the symbol/message threshold, below the message-gap
    band t_off + G - 2J): copy 3's trailing dark fits no class, so copy 3 is invalid. The stray
    itself is voted on its own (host/receiver/transmissions.py: a new vote group at every boundary
    dark outside the message-gap band), an invalid message."""
    want, e = _edges(300_000)
    stray = _pulse(int(e[-1]) + 23_000)
    out = _stream(np.concatenate([e, stray]), start_us=0)
    assert _statuses(out, want) == [["ok", "ok", "invalid"]]
    assert [m.status for m, _ in out] == ["ok", "invalid"]
    assert [m.agree for m, _ in out if m.symbols == want] == [2]
    # the receiver: the stray is decoded with the transmission (copy 3 judged by the stray's dark,
    # so 2 of 3 agree), not after it was emitted
    msgs = _decode(np.concatenate([e, stray]))
    assert _value(msgs, want) == [("ok", 3)]
    assert [m.agree for m in msgs if m.symbols == want] == [2]


def test_leading_dark_between_the_classes_rejects_the_first_copy():
    """A second transmission 60 ms after the first (neither G +- 2J nor >= G_T - 2J): its first copy
    follows a dark known exactly from the previous decode, which fits no class: invalid."""
    want, e = _edges(300_000)
    second = e + (int(e[-1]) - int(e[0]) + 60_000)
    assert int(second[0]) - int(e[-1]) == 60_000
    out = _stream(np.concatenate([e, second]), start_us=0)
    assert _statuses(out, want) == [["ok", "ok", "ok"], ["invalid", "ok", "ok"]]
    assert "fits no copy-boundary class" in out[1][1][0].reason
    # 101 ms (>= G_T - 2J): fits the transmission gap
    later = e + (int(e[-1]) - int(e[0]) + 101_000)
    assert _statuses(_stream(np.concatenate([e, later]), start_us=0), want) == [["ok"] * 3] * 2


def test_first_copy_without_enough_observed_dark_is_incomplete():
    """Observation began 2 ms before the first pulse: copy 1 may have lost its beginning."""
    want, e = _edges(300_000)
    assert _statuses(_stream(e, start_us=int(e[0]) - 2_000), want) == [["incomplete", "ok", "ok"]]
    assert _statuses(_stream(e, start_us=int(e[0]) - 20_000), want) == [["ok", "ok", "ok"]]


def test_receiver_gives_each_track_its_observation_start():
    """A track born at its first pulses: its decoder's observation start is no later than the first
    edge and no earlier than the detection window allows (the steps PulseStage reads back)."""
    want, e = _edges(300_000)
    ev = render([e], [LED], seed=3, noise_hz=0.0)
    rx = Receiver(CB, ReceiverConfig())
    rx.feed(ev)
    starts = [d.start_us for d in rx.decoders.values()]
    window = rx.cfg.detect_window_us + rx.cfg.step_us
    assert starts and all(s is not None and int(e[0]) - window <= s <= int(e[0]) for s in starts)


def test_receiver_does_not_count_a_failed_copy_as_agreement():
    """Two copies of a wrong value: one passes its check, the other has the same data but a failed
    check. The receiver needs 2 agreeing copies; the failed one is not one of them."""
    from npulse.protocol import check, timeline

    rule = check.rule_of(CB)
    names = messages.mode1_value(CB, "gyroscope", "x", 0.258).per_led[0]
    wrong = [CB.symbol(n).pulses for n in names]
    wrong[4] += 1
    good = wrong + [rule.check_count(wrong)]
    bad = good[:-1] + [good[-1] % CB.link.check_modulus_digit + 1]
    parts, s = [], 300_000
    for counts in (good, bad):
        for p in counts:
            parts.append(timeline.symbol_pulse_edges(s, p, L.t_p, L.t_on))
            s += p * L.t_p + L.B
        s += L.G - L.B
    got = _decode(np.concatenate(parts))
    want = tuple(CB.by_pulses[c].name for c in wrong)
    assert [m.status for m in got if m.symbols == want] == ["incomplete"]
