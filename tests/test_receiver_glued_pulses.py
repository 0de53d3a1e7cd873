"""A stray pulse glued to a copy's pulse on a code dark is dropped before decoding
(host/receiver/transmissions.py ``glued_pulses``). Issue 12, uav-mode2-near-props tuning seed 1035,
LED 1: a few ON events t_off + 0.23 ms after the last fall of symbol '1' (6 pulses) made a rise, the
next symbol's rise read as a missed fall (an inserted fall t_on later): '2' (7 pulses) and a dark of
8.8 ms, out of band, after it, in copies 1 and 3 (``2 2 2 2 2 2`` for ``2 1 2 2 2 2``, incomplete).
Small pulse lists, no simulator."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from npulse.host.receiver.stream_decode import StreamDecoder
from npulse.host.receiver.transmissions import glued_pulses
from npulse.protocol import messages
from npulse.protocol.generated import Paper90Codec
from npulse.protocol.timeline import build_timeline

CB = Paper90Codec.codebook()
L = CB.link
MSG = ("2", "1", "2", "2", "2", "2")


def _edges(msg=MSG, start_us=100_000):
    tl = build_timeline(CB, [messages.Transmission(tuple(tuple(msg) for _ in range(L.leds)), None, None)])
    copies = [(c.start_us, c.end_us) for c in tl.copies if c.led == 0]
    return np.asarray(tl.edges[0], dtype=np.int64) + start_us, [(a + start_us, b + start_us) for a, b in copies]


def _symbol_end_falls(e, start, end):
    """Falls inside the copy [start, end) followed by a symbol gap (the last pulse of a symbol)."""
    r, f = e[0::2], e[1::2]
    return [int(f[i]) for i in range(f.size - 1) if start <= f[i] < end and abs(r[i + 1] - f[i] - L.t_off - L.B) <= 10]


def _glue(e, fall, after_us=L.t_off + 230, on_us=L.t_on):
    return np.sort(np.concatenate([e, [fall + after_us, fall + after_us + on_us]]))


def _inserted_at(e, times):
    """Per edge of ``e``: whether it is one of ``times`` (the pulse stage inserted it)."""
    return np.isin(e, np.asarray(times, dtype=np.int64))


def _decode_all(e, inserted=None):
    dec = StreamDecoder(CB, "dynamic", start_us=0)
    dec.add(np.asarray(e, dtype=np.int64), None, inserted)
    out = dec.poll(int(e[-1]) + L.t_off + L.G_T + 1)
    return [(m.status, m.symbols, m.agree) for m, _ in out], dec


def test_a_stray_pulse_glued_on_a_code_dark_no_longer_costs_the_message():
    """The 1035 case in copies 1 and 3: the end of symbol '1' (2nd symbol) with a pulse glued 1.23 ms
    after its fall. Before the rule: copies 1 and 3 read '2' there and are invalid, 1 of 3 agree
    (incomplete). With it: the two glued pulses dropped, 3 of 3 agree."""
    e, copies = _edges()
    ins = []
    for k in (0, 2):
        fall = _symbol_end_falls(e, *copies[k])[1]  # the fall ending symbol '1'
        e = _glue(e, fall)
        ins.append(fall + L.t_off + 230 + L.t_on)  # the stray pulse's fall: inserted (no OFF burst)
    got, dec = _decode_all(e, _inserted_at(e, ins))
    assert got == [("ok", MSG, 3)]
    assert dec.glued_pulses_dropped == 2


def test_without_an_inserted_fall_nothing_is_dropped():
    """The same pulses with falls seen from bursts: by timing alone the next symbol's first pulse could
    be the stray one as well (its removal also leaves darks in band: '2 2 1 ...', a wrong reading that
    looks right), so nothing is dropped and the message is lost, never misread."""
    e, copies = _edges()
    for k in (0, 2):
        e = _glue(e, _symbol_end_falls(e, *copies[k])[1])
    assert glued_pulses(CB, e, np.zeros(e.size, dtype=bool)).size == 0
    got, dec = _decode_all(e)
    assert dec.glued_pulses_dropped == 0
    assert not [g for g in got if g[0] == "ok" and g[1] != MSG]
    assert ("ok", MSG, 3) not in got


def test_a_pulse_glued_before_a_symbols_first_pulse_is_kept():
    """The mirror (a pulse ending t_off + 0.23 ms before the first rise of symbol 3 in copy 2, its fall
    inserted): the dark before it is out of band, not t_off: not this rule's case (the dark rule,
    pulses.py, already asks a rise there for a full burst)."""
    e, copies = _edges()
    fall = _symbol_end_falls(e, *copies[1])[1]
    rise = fall + L.t_off + L.B
    e = np.sort(np.concatenate([e, [rise - L.t_off - 230 - L.t_on, rise - L.t_off - 230]]))
    assert glued_pulses(CB, e, _inserted_at(e, [rise - L.t_off - 230])).size == 0


def test_a_pulse_with_no_symbol_gap_without_it_is_kept():
    """A pulse glued after a pulse inside a symbol (the dark after it leads to the symbol's next pulse,
    1.2 ms: not a symbol gap without it): not this rule's case; nothing dropped, nothing made ok."""
    e, copies = _edges()
    r, f = e[0::2], e[1::2]
    i = int(np.searchsorted(f, copies[0][0])) + 1  # a fall inside symbol 1
    e2 = _glue(e, int(f[i]), after_us=L.t_off - 400, on_us=200)
    assert glued_pulses(CB, e2, _inserted_at(e2, [int(f[i]) + L.t_off - 200])).size == 0


@settings(max_examples=40, deadline=None)
@given(msgs=st.lists(st.lists(st.sampled_from([s.name for s in CB.symbols][:14]), min_size=1, max_size=8),
                     min_size=1, max_size=3),
       seed=st.integers(0, 2**31 - 1))
def test_no_pulse_of_any_symbol_sequence_is_dropped_within_the_jitter_bound(msgs, seed):
    """Any symbols, transmissions one after another, every edge moved by up to J, every fall flagged
    inserted: nothing is dropped (the rule's claim: it needs a dark out of every band beside the pulse)."""
    trs = [messages.Transmission(tuple(tuple(m) for _ in range(L.leds)), None, None) for m in msgs]
    e = build_timeline(CB, trs).edges[0] + 10_000
    rng = np.random.default_rng(seed)
    moved = np.maximum.accumulate(e + rng.integers(-L.jitter_us, L.jitter_us + 1, e.size))
    assert glued_pulses(CB, moved, np.arange(moved.size) % 2 == 1).size == 0


def test_the_receiver_hands_the_inserted_flags_through_the_dark_gate():
    """``receiver._inserted``: the gate passes a suffix of a step's edges, or prepends a good pulse's rise
    from an earlier step (not among this step's edges: found from a burst, so not inserted)."""
    from npulse.host.receiver.receiver import _inserted

    t_all = np.array([10, 20, 30, 40], dtype=np.int64)
    ins_all = np.array([False, True, False, True])
    assert _inserted(t_all, ins_all, t_all[1:]).tolist() == [True, False, True]
    assert _inserted(t_all, ins_all, np.array([5, 10, 20, 30, 40])).tolist() == [False, False, True, False, True]
    assert _inserted(t_all[:0], ins_all[:0], np.array([5])).tolist() == [False]
    assert _inserted(t_all, ins_all, t_all[:0]).size == 0
