"""The sweep rule (host/receiver/sweeps.py) on a LED's own pixel in the dark lab at t_p 500 µs (issue
14): after a symbol's last fall the pixel's level decays slowly in the dark (the photoreceptor's
hyperbolic decay, host/sim/pixel.py, and the late events' latency jitter of up to ~300 µs at low
intensity), so its OFF tail runs through the whole inter-symbol gap B with pauses longer than
``sweep_us`` (125 µs here): each pause a repeat, two repeats a "sweep". Such a sweep held its mark
for twice its period (~0.5 ms) past the tail's last event, into the next symbol's first pulse: that
pulse was lost on the LED's brightest pixels and the symbol read one pulse short (indoor-dark seed
2000 at 3.2 s, "dark interval 3276 µs outside its class band"; MAR 80 % on seeds 2000-2004). A
polarity change now ends a sweep of repeats farther apart than the sensor's latency spread
(``sweep_spread_us``, 300 µs); blades still are swept. Small synthetic arrays."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from npulse.host.receiver import Receiver, ReceiverConfig
from npulse.host.receiver.sweeps import SweepMask
from npulse.protocol.codebook import load_codebook

from receiver_synth import events

CB500 = load_codebook(Path(__file__).resolve().parents[1] / "codebooks" / "fast" / "paper-90-tp500us.yaml")


def _tail(t_fall: int, t_next: int, rng) -> list[int]:
    """The OFF tail of a fall at ``t_fall`` on a bright pixel in the dark, until the next rise at
    ``t_next``: one event per threshold step of a hyperbolic decay (each step takes e^0.25 = 1.28 x
    the time since the fall of the one before, from 20 µs), each delayed by up to 300 µs of latency
    jitter (the simulator's cap at low intensity)."""
    out, tau = [], 20.0
    while t_fall + tau < t_next:
        out.append(t_fall + int(tau) + int(rng.integers(0, 300)))
        tau *= 1.284
    return [t for t in out if t < t_next]


def _sorted(ev):
    return ev[np.argsort(ev["t"], kind="stable")]


def _mask():
    rx = Receiver(CB500, ReceiverConfig())
    sweep_us, hold_us = rx.sweeps.sweep_us, rx.sweeps.hold_max_us
    assert sweep_us == 125  # from the link: 0.5 min(t_on, t_off), t_p 500 µs
    return SweepMask(16, 16, sweep_us, hold_us)


def test_a_leds_slow_dark_tails_do_not_sweep_its_next_pulse_and_blades_still_are_swept():
    L = CB500.link
    rng = np.random.default_rng(7)
    xs, ys, ts, ps = [], [], [], []
    firsts = []  # the events of each symbol's first pulse (rise .. fall)
    t0 = 10_000
    for pulses in (4, 2, 3, 5):  # symbols of 4, 2, 3, 5 pulses, B dark between them
        firsts.append((t0, t0 + L.t_on))
        for j in range(pulses):
            r, f = t0 + j * L.t_p, t0 + j * L.t_p + L.t_on
            ts += [r + d for d in (5, 15, 30, 60)]; ps += [1] * 4
            ts += [f + d for d in (10, 40, 90)]; ps += [0] * 3
        t_fall = t0 + (pulses - 1) * L.t_p + L.t_on
        t0 = t_fall + L.B
        tail = _tail(t_fall + 90, t0, rng)
        ts += tail; ps += [0] * len(tail)
    n_led = len(ts)
    xs += [5] * n_led; ys += [5] * n_led
    # pixel (1, 1): a blade edge that fires only OFF, every 5 ms; pixel (2, 1): a blade whose dark
    # blade dims the pixel for 80 µs (OFF, then ON: two changes closer than sweep_us), every 5 ms
    for tb in range(0, 40_000, 5_000):
        xs += [1, 1]; ys += [1, 1]; ts += [tb, tb + 20]; ps += [0, 0]
        xs += [2, 2]; ys += [1, 1]; ts += [tb + 7, tb + 87]; ps += [0, 1]
    ev = _sorted(events(xs, ys, ts, ps))
    led = (ev["x"] == 5)
    tails_long = np.diff(np.sort(ev["t"][led & (ev["p"] == 0)])).max()
    assert tails_long > 2 * 125  # the tail does pause longer than sweep_us
    clutter = _mask().run(ev, np.ones(ev.size, dtype=bool))
    for a, b in firsts:  # every symbol's first pulse is the LED's, on its own pixel
        assert not clutter[led & (ev["t"] >= a) & (ev["t"] < b)].any(), (a, b)
    assert not clutter[led & (ev["p"] == 1)].any()  # no rise of the LED's is swept
    off_blade = (ev["x"] == 1)
    assert clutter[off_blade & (ev["t"] >= 10_000)].all()  # swept from its second repeat on
    assert not clutter[off_blade & (ev["t"] < 10_000)].any()
    dip_blade = (ev["x"] == 2)
    assert clutter[dip_blade & (ev["t"] >= 5_087)].all()  # swept from its second pass's second change on
    assert not clutter[dip_blade & (ev["t"] < 5_000)].any()


def test_a_sweep_of_far_repeats_ends_at_the_pixels_next_change_and_near_repeats_and_changes_do_not():
    """The rule itself (``spread_us`` 300 µs): OFF, OFF, OFF 400 µs apart make a repeat sweep (the
    third is swept); the ON after them is a polarity change and ends it (two level changes the same
    way, now the other way: the pixel alternated, as a LED does). OFF runs 150 µs apart (one
    blade pass's OFF split by latency jitter) keep their mark across the ON as the blade leaves. A
    sweep of two changes (OFF then ON 60 µs later, twice) keeps its mark across later changes."""
    m = _mask()
    far = events([1] * 6, [1] * 6, [0, 400, 800, 900, 910, 930], [0, 0, 0, 1, 1, 1])
    near = events([2] * 6, [2] * 6, [0, 150, 300, 400, 410, 430], [0, 0, 0, 1, 1, 1])
    chg = events([3] * 6, [3] * 6, [0, 60, 5_000, 5_060, 5_300, 5_500], [0, 1, 0, 1, 0, 1])
    ev = _sorted(np.concatenate([far, near, chg]))
    clutter = m.run(ev, np.ones(ev.size, dtype=bool))
    assert clutter[ev["x"] == 1].tolist() == [False, False, True, False, False, False]
    assert clutter[ev["x"] == 2].tolist() == [False, False, True, True, True, True]
    assert clutter[ev["x"] == 3].tolist() == [False, False, False, True, True, True]
    assert m.spread_us == 300 == ReceiverConfig().sweep_spread_us
