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
