"""A stray pulse in a copy gap is dropped before decoding (host/receiver/transmissions.py
``gap_pulses``; SPEC.md Sect. 5). Issue 12, uav-mode3-near-props: a blade pass beside LED 1 / 3,
or the moving frame edge over LEDs 2 / 4, put one pulse in the 31 ms dark between two LED-ID
copies; both darks beside it left their band and both copies were invalid (15 of 26 lost IDs).
Small pulse lists and rendered scenes, no simulator."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from npulse.host.receiver import Receiver, ReceiverConfig
from npulse.host.receiver.stream_decode import StreamDecoder
from npulse.host.receiver.transmissions import gap_pulses, gap_rule_applies
from npulse.protocol import messages
from npulse.protocol.generated import Paper90Codec
from npulse.protocol.timeline import build_timeline

from receiver_synth import render

CB = Paper90Codec.codebook()
L = CB.link
POS = [(400, 300), (480, 300), (400, 380), (470, 390)]


def _mode3(start_us=100_000):
    tl = build_timeline(CB, [messages.mode3_ids(CB, start_us=start_us)])
    return tl, tl.edges


def _copy_ends(tl, led):
    """(start, last fall) of each copy of ``led``."""
    return [(c.start_us, c.end_us - L.t_off) for c in tl.copies if c.led == led]


def _with_pulse(e, rise, on_us=400):
    out = np.sort(np.concatenate([e, [rise, rise + on_us]]))
    return out


def _decode_all(e, scheme="dynamic"):
    dec = StreamDecoder(CB, scheme, start_us=0)
    dec.add(np.asarray(e, dtype=np.int64))
    out = dec.poll(int(e[-1]) + L.t_off + L.G_T + 1)
    return [(m.status, m.symbols, m.agree) for m, _ in out], dec


def _stray_in_gap(led=2, gap=0, frac=0.5):
    """LED ``led``'s mode-3 edges with one stray pulse at ``frac`` of its copy gap ``gap``."""
    tl, edges = _mode3()
    e = edges[led]
    ends = _copy_ends(tl, led)
    fall = ends[gap][1]
    rise = int(fall + frac * (L.t_off + L.G))
    return _with_pulse(e, rise), tl


def test_a_stray_pulse_in_a_copy_gap_no_longer_breaks_both_copies():
    """LED 3's ID, a 0.4 ms pulse 12 ms into the dark after copy 1 (both darks in the message class,
    out of band). Before the rule: copies 1 and 2 invalid, only copy 3 ok (incomplete, 1 of 3)."""
    e, _ = _stray_in_gap(led=2, gap=0, frac=0.4)
    got, dec = _decode_all(e)
    assert got == [("ok", ("LED_3",), 3)]
    assert dec.gap_pulses_dropped == 1


def test_a_stray_pulse_that_merges_two_copies_is_dropped_too():
    """The pulse in the middle of the gap: both darks (~15 ms) read as symbol gaps, copies 1 and 2
    merged into one copy ``LED_3 LED_1 LED_3`` (out of band, invalid)."""
    e, _ = _stray_in_gap(led=2, gap=1, frac=0.5)
    got, dec = _decode_all(e)
    assert got == [("ok", ("LED_3",), 3)]
    assert dec.gap_pulses_dropped == 1


def test_the_decoder_waits_while_the_last_pulse_may_be_a_stray_one():
    """A stray pulse 3 ms after copy 2 of LED 1's ID, polled 21 ms after it (the message-gap
    threshold) before copy 3 came: counted as copy 3 it would close the transmission (R copies in)
    and copy 3 would be decoded alone. The decoder waits, and the three copies vote together."""
    tl, edges = _mode3()
    e = edges[0]
    (_, _), (_, f2), (s3, _) = _copy_ends(tl, 0)
    rise = f2 + 3_000
    e = _with_pulse(e, rise)
    dec = StreamDecoder(CB, "dynamic", start_us=0)
    early = e[e < s3]
    dec.add(early)
    t_poll = int(early[-1]) + int(L.t_off + (L.B + L.G) / 2) + 10
    assert t_poll < s3
    out = dec.poll(t_poll)
    assert out == []
    dec.add(e[e >= s3])
    out += dec.poll(int(e[-1]) + L.t_off + L.G_T + 1)
    assert [(m.status, m.symbols, m.agree) for m, _ in out] == [("ok", ("LED_1",), 3)]


def test_receiver_reads_both_ids_with_stray_pulses_in_their_gaps():
    """Rendered scene: LEDs 1 and 3 send their IDs, each with a stray pulse in one copy gap (as the
    blade passes 1-3 px off LED 1 and LED 3 in uav-mode3-near-props). Before the rule neither ID had
    two good copies (LED 1: copies 2, 3 invalid; LED 3: copies 1, 2 invalid): no ok ID at all."""
    tl, edges = _mode3()
    e0 = _with_pulse(edges[0], _copy_ends(tl, 0)[1][1] + 14_000)
    e2 = _with_pulse(edges[2], _copy_ends(tl, 2)[0][1] + 9_000)
    rx = Receiver(CB, ReceiverConfig())
    msgs = rx.feed(render([e0, e2], [POS[0], POS[2]], seed=3, noise_hz=500.0)) + rx.flush()
    ids = sorted((m.content.led_id, m.status, m.agree) for m in msgs if m.content.kind == "led_id")
    assert ids == [(1, "ok", 3), (3, "ok", 3)]


def test_a_real_lone_pulse_is_never_dropped():
    """LED 1's three copies (each one lone pulse) with a stray pulse right before copy 2: the stray
    one is dropped (the dark from copy 1 to copy 2 is a copy gap), copy 2 never is."""
    tl, edges = _mode3()
    e = edges[0]
    (_, f1), (s2, _), _ = _copy_ends(tl, 0)
    e = _with_pulse(e, s2 - 5_000)
    idx = gap_pulses(CB, e)
    assert idx.tolist() == [1]  # pulse 0 is copy 1, pulse 1 the stray one, pulse 2 copy 2
    got, _ = _decode_all(e)
    assert got == [("ok", ("LED_1",), 3)]


def test_two_stray_pulses_in_one_gap_are_dropped_as_one_run():
    """Two blade passes in one gap (uav-mode3-near-props seed 1010, LED 1 at 1.7 s: two pulses in
    copy gap 1): neither alone leaves a copy gap, the two together do."""
    tl, edges = _mode3()
    e = edges[2]
    f1 = _copy_ends(tl, 2)[0][1]
    e = _with_pulse(_with_pulse(e, f1 + 8_000), f1 + 20_000)
    assert gap_pulses(CB, e).tolist() == [3, 4]  # pulses 0-2 copy 1, then the two stray ones
    got, dec = _decode_all(e)
    assert got == [("ok", ("LED_3",), 3)]
    assert dec.gap_pulses_dropped == 2


def test_a_pulse_glued_to_a_copy_is_not_dropped():
    """A pulse one period before copy 2 of LED 4 (dark 1 ms before the copy: it reads as a fifth
    pulse, seed 1011 at 236 ms): not lone, so not dropped; copies 1 and 2 stay invalid (the gap
    between them 29 ms), only copy 3 is good: lost, and never read as another count."""
    tl, edges = _mode3()
    e = edges[3]
    s2 = _copy_ends(tl, 3)[1][0]
    e = _with_pulse(e, s2 - L.t_p, on_us=L.t_on)
    assert gap_pulses(CB, e).size == 0
    got, dec = _decode_all(e)
    assert dec.gap_pulses_dropped == 0
    assert not [g for g in got if g[0] == "ok" and g[2] >= 2]
    assert all(sym == ("LED_4",) for status, sym, _ in got if status == "ok")


def test_the_rule_is_off_where_a_one_pulse_symbol_can_fill_a_copy_gap():
    """A codebook with t_p + 2B = G (B = 7 t_p, G = 15 t_p): a one-pulse symbol between two symbol
    gaps would leave exactly a copy gap; the rule does not apply there (nor with B = 2 t_p, G = 8
    t_p: two one-pulse symbols, 2 t_p + 3B = G)."""
    bad = replace(CB, link=replace(L, symbol_off_periods=7))
    assert L.t_p + 2 * bad.link.B == bad.link.G
    assert gap_rule_applies(CB) and not gap_rule_applies(bad)
    e, _ = _stray_in_gap(led=2, gap=0, frac=0.4)
    assert gap_pulses(bad, e).size == 0
    bad2 = replace(CB, link=replace(L, symbol_off_periods=2, message_gap_periods=8))
    assert not gap_rule_applies(bad2)


def _all_modes_edges(start_us):
    trs = [messages.mode3_ids(CB, start_us=start_us),
           messages.mode2_values(CB, "accelerometer", (0.12, -9.81, 0.53), start_us=start_us + 600_000),
           messages.mode1_value(CB, "gyroscope", "x", -1.5, start_us=start_us + 1_500_000)]
    return build_timeline(CB, trs).edges


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_no_pulse_of_a_transmission_is_dropped_within_the_jitter_bound(seed):
    """Every edge of mode 3, mode 2 and mode 1 transmissions moved by up to J: nothing is dropped
    (the rule's claim: no pulse of a transmission in its timing passes for a stray one)."""
    rng = np.random.default_rng(seed)
    J = L.jitter_us
    for e in _all_modes_edges(50_000):
        moved = e + rng.integers(-J, J + 1, e.size)
        moved = np.maximum.accumulate(moved)  # edges stay in order
        assert gap_pulses(CB, moved).size == 0


NAMES = [s.name for s in CB.symbols]


@settings(max_examples=40, deadline=None)
@given(msgs=st.lists(st.lists(st.sampled_from(NAMES[:12]), min_size=1, max_size=8), min_size=1, max_size=3),
       seed=st.integers(0, 2**31 - 1))
def test_no_pulse_of_any_symbol_sequence_is_dropped_within_the_jitter_bound(msgs, seed):
    """Any symbols (one-pulse LED IDs side by side, digit 0 between symbol gaps: the cases the
    codebook check ``gap_rule_applies`` is about), transmissions one after another, every edge
    moved by up to J: nothing is dropped."""
    trs = [messages.Transmission(tuple(tuple(m) for _ in range(L.leds)), None, None) for m in msgs]
    e = build_timeline(CB, trs).edges[0] + 10_000
    rng = np.random.default_rng(seed)
    moved = np.maximum.accumulate(e + rng.integers(-L.jitter_us, L.jitter_us + 1, e.size))
    assert gap_pulses(CB, moved).size == 0
