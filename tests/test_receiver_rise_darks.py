"""The dark rule (host/receiver/pulses.py, issue 12): a rise at a dark after the last fall that the
code never makes needs a full burst. uav-mode2-near-props tuning seeds 1030 and 1032: a dark LED's
pixels kept making a few ON events between its pulses (1-3 per 250 µs), the pulse stage took four or
five of them as a rise 2-7 ms after a fall, and the LED's own next rise then read as a missed fall:
one pulse more in the symbol (copy 3 read '... 2' for '... 1', copy 2 LANDING for '9 6'), and with two
copies broken the message was lost. Small rendered scenes, no simulator."""

from __future__ import annotations

import numpy as np

from npulse.host.receiver import Receiver, ReceiverConfig
from npulse.host.receiver.pulses import PulseParams
from npulse.protocol import messages
from npulse.protocol.generated import Paper90Codec
from npulse.protocol.timeline import build_timeline

from receiver_synth import events, render

CB = Paper90Codec.codebook()
L = CB.link
POS = (400, 300)


def _mode2_x():
    """LED 1's x value of a mode-2 transmission (axis digit + float5: 6 symbols, 3 copies)."""
    tl = build_timeline(CB, [messages.mode2_values(CB, "altitude", {"x": 19.6032}, start_us=100_000)])
    return tl, tl.edges[0]


def _trickle(t0: int, n: int = 7, spread_us: int = 300, seed: int = 0) -> np.ndarray:
    """``n`` ON events within ``spread_us`` from ``t0`` on the LED's centre pixels (what a dark LED's
    lit pixels leak between its pulses)."""
    rng = np.random.default_rng(seed)
    t = np.sort(t0 + rng.integers(0, spread_us, n))
    x = POS[0] + rng.integers(-1, 2, n)
    y = POS[1] + rng.integers(-1, 2, n)
    return events(x, y, t, np.ones(n, dtype=np.int8))


def _scene(falls_after: list[int]):
    """LED 1's x value rendered (26 events per edge), with a trickle of ON events 6 ms after the fall
    that ends symbol 1 of each copy listed (inside the 11 ms symbol gap: no rise of the code there)."""
    tl, e = _mode2_x()
    ev = render([e], [POS], seed=5, noise_hz=300.0)
    copies = [c for c in tl.copies if c.led == 0]
    extra = []
    for k in falls_after:
        c = copies[k]
        first = e[(e >= c.start_us) & (e < c.end_us)]
        # the first symbol's last fall: the first dark longer than t_off + 2J inside the copy
        darks = first[2::2] - first[1:-1:2]
        j = int(np.flatnonzero(darks > L.t_off + 2 * L.jitter_us)[0])
        extra.append(_trickle(int(first[1 + 2 * j]) + 6_000, seed=k))
    all_ev = np.concatenate([ev] + extra)
    return tl, all_ev[np.argsort(all_ev["t"], kind="stable")]


def _x_messages(ev, **cfg):
    rx = Receiver(CB, ReceiverConfig(**cfg))
    msgs = rx.feed(ev) + rx.flush()
    return [m for m in msgs if m.kind == "led"]


def test_a_trickle_of_on_events_in_a_symbol_gap_makes_no_pulse():
    """ON events 6 ms into the symbol gap of copies 2 and 3 (a dark of 6 ms: neither t_off nor
    t_off + B ± 2J). Without the rule both copies gain a pulse and the value is lost (1 of 3 agree);
    with it the three copies agree."""
    tl, ev = _scene([1, 2])
    want = tl.copies[0].symbols
    got = _x_messages(ev)
    assert [(m.status, m.symbols, m.agree) for m in got] == [("ok", want, 3)]
    before = _x_messages(ev, rise_darks=False)
    assert not any(m.status == "ok" and m.symbols == want for m in before)


def test_a_full_burst_off_the_code_darks_is_still_a_rise():
    """A pulse lost inside a symbol leaves a dark of t_off + t_p (no code dark): the LED's next rise,
    a full burst, is still its rise, so the copies beside the loss keep their other symbols."""
    tl, e = _mode2_x()
    copies = [c for c in tl.copies if c.led == 0]
    c = copies[1]
    inside = e[(e >= c.start_us) & (e < c.end_us)]
    lost = (int(inside[2]), int(inside[3]))  # the second pulse of copy 2
    e2 = e[(e != lost[0]) & (e != lost[1])]
    ev = render([e2], [POS], seed=6, noise_hz=300.0)
    got = _x_messages(ev)
    want = tl.copies[0].symbols
    assert [(m.status, m.symbols) for m in got] == [("ok", want)]
    assert got[0].copy_symbols[0] == want and got[0].copy_symbols[2] == want


def test_the_rule_is_for_dynamic_timing_only():
    """Fixed frames and ASCII bits put rises at any multiple of t_p: no dark check there."""
    for scheme in ("fixed", "ascii"):
        rx = Receiver(CB, ReceiverConfig(scheme=scheme))
        assert not rx.pulses.prm.dark_check
    rx = Receiver(CB, ReceiverConfig())
    assert rx.pulses.prm.dark_check
    assert rx.pulses.prm.darks == (L.t_off, L.t_off + L.B, L.t_off + L.G, L.t_off + L.G_T)
    assert not Receiver(CB, ReceiverConfig(rise_darks=False)).pulses.prm.dark_check
    assert PulseParams(64, 400, 2, 8, 1000, 2000, 300, 250).kernel_params().size == 15


# -- stray pulses glued in front of a copy (transmissions.lead_pieces) -------------------------------


def _glued_scene():
    """LED 1's x value: three clutter pulses (good pulses: the dark gate opens) ending 17 ms before
    copy 1 (no copy holds a 17 ms dark inside: copy 1 reads them as its first symbols), and copy 3
    with the first pulse of its symbol 4 lost (its symbols 3 and 4 not vouched). Copy 2 is clean."""
    tl, e = _mode2_x()
    copies = [c for c in tl.copies if c.led == 0]
    s1 = copies[0].start_us
    clutter = [s1 - 18_000 - k * 4_700 for k in (2, 1, 0)]
    c3 = e[(e >= copies[2].start_us) & (e < copies[2].end_us)]
    darks = c3[2::2] - c3[1:-1:2]
    gaps = np.flatnonzero(darks > L.t_off + 2 * L.jitter_us)  # symbol gaps of copy 3: before symbols 2, 3, ...
    first_of_4 = int(c3[2 + 2 * gaps[2]])  # the first rise of symbol 4
    lost = (first_of_4, first_of_4 + L.t_on)
    e2 = np.sort(np.concatenate([e[(e != lost[0]) & (e != lost[1])],
                                 np.ravel([(r, r + L.t_on) for r in clutter])]))
    return tl, e2


def test_clutter_pulses_glued_in_front_of_copy_1_do_not_cost_the_message():
    """uav-mode2-near-props tuning seed 1030: copy 1 read ``0 LED_4 8 1 1 1 9 6 1`` (clutter before the
    LED's first copy), copy 3 had a fault of its own; only copy 2 was whole and the value was lost. The
    piece of copy 1 after the 17 ms dark supports the symbols copy 3 does not vouch for."""
    tl, e = _glued_scene()
    want = tl.copies[0].symbols
    ev = render([e], [POS], seed=7, noise_hz=300.0)
    got = _x_messages(ev)
    oks = [(m.symbols, m.agree) for m in got if m.status == "ok"]
    assert oks == [(want, 2)]
    m = next(m for m in got if m.status == "ok")
    assert m.copy_symbols[0] == want  # copy 1 read from after the dark: the clutter is not its own


def test_a_lead_piece_is_read_only_where_it_has_an_ok_copys_length():
    """``with_pieces``: a piece replaces its copy only when the piece has the length of an ok copy of
    its group and the copy has not (a copy that lost a pulse keeps its own reading)."""
    from npulse.host.receiver.stream_decode import StreamDecoder
    from npulse.host.receiver.transmissions import lead_pieces

    tl, e = _glued_scene()
    dec = StreamDecoder(CB, "dynamic", start_us=0)
    dec.add(np.asarray(e, dtype=np.int64))
    out = dec.poll(int(e[-1]) + L.t_off + L.G_T + 1)
    want = tl.copies[0].symbols
    assert [(m.status, m.symbols, m.agree) for m, _ in out] == [("ok", want, 2)]
    from npulse.protocol.decoder import decode_edges
    copies = decode_edges(CB, [e], "dynamic", min_agree=1).copies
    alt = lead_pieces(CB, e, copies)
    assert 0 in alt and alt[0].symbols == want and alt[0].vouched()[0] is False
    assert all(len(alt[i].symbols) != len(want) for i in alt if i != 0)  # copy 3's piece: not its length


def test_after_a_fall_that_ended_no_good_pulse_a_weak_rise_still_counts():
    """The darks are counted from the LED's own fall (one that ended a good pulse). Here a clutter
    pulse (full ON and OFF bursts 2.5 ms apart: no good pulse) follows the LED's pulse; the LED's next
    rise, a weak burst (8 events, under three quarters of its mean 20) 3.3 ms after the clutter's fall,
    is still a rise — counted from the clutter's fall the rule would drop it (the LED's fall then
    inserts a rise, which makes no good pulse) and every weak rise after it."""
    from npulse.host.receiver.pulses import extract_edges, new_state
    from test_receiver_fast_link import _one_track

    def burst(t0, n, pol):
        t = t0 + np.arange(n) * 10
        return events(np.full(n, 20), np.full(n, 20), t, np.full(n, pol, dtype=np.int8))

    parts = []
    t = 10_000
    for _ in range(4):  # the LED's own pulses: the mean burst becomes ~20 events
        parts += [burst(t, 20, 1), burst(t + L.t_on, 20, 0)]
        t += L.t_p
    f0 = t - L.t_p + L.t_on
    parts += [burst(f0 + 4_000, 20, 1), burst(f0 + 6_500, 20, 0)]  # clutter: a rise, a fall 2.5 ms later
    weak = f0 + 6_500 + 3_300
    parts += [burst(weak, 8, 1), burst(weak + L.t_on, 20, 0)]
    ev = np.concatenate(parts)
    cfg = ReceiverConfig(width=64, height=64).resolved(L)
    r = cfg.resolve(CB.link)
    prm = PulseParams(64, cfg.burst_us, cfg.burst_min, cfg.burst_strong_min, r.link.t_on, r.link.t_p, r.guard_us,
                      r.good_us, **PulseParams.code_darks(r.link)).kernel_params()
    label, coarse, cx, cy, off = _one_track()
    _, times, levels = extract_edges(ev, np.ones(ev.size, dtype=bool), coarse, label, new_state(1), cx, cy, off, prm)
    found = levels[np.abs(times - weak) < 200]
    # a rise from the burst (level 1), not one inserted for a missed burst (level 3: no good pulse then)
    assert found.tolist() == [1], (times, levels)
