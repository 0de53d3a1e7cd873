"""Issue 14 item 1: every receiver time follows the codebook's link, and edge extraction never
produces out-of-order edges (a hypothesis property test at t_p = 100 µs)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from npulse.host.events.dtype import EVENT_DTYPE
from npulse.host.receiver import Receiver, ReceiverConfig
from npulse.host.receiver.config import LINK_RULES
from npulse.host.receiver.pulses import BLOCK_SHIFT, PulseParams, extract_edges, new_state
from npulse.host.receiver.sweeps import SweepMask
from npulse.protocol import messages
from npulse.protocol.codebook import load_codebook
from npulse.protocol.generated import Paper90Codec
from npulse.protocol.timeline import build_timeline

from receiver_synth import render

FAST = Path(__file__).resolve().parents[1] / "codebooks" / "fast"
CB100 = load_codebook(FAST / "paper-90-tp100us.yaml")
PAPER = Paper90Codec.codebook()


def test_link_rules_give_the_papers_values_at_its_link():
    c = ReceiverConfig().resolved(PAPER.link)
    assert (c.step_us, c.detect_window_us, c.neighbour_us, c.burst_us) == (5_000, 20_000, 2_000, 400)
    assert (c.track_timeout_us, c.tentative_timeout_us, c.lock_us) == (10_000_000, 100_000, 250_000)
    assert (c.history_every_us, c.reacquire_after_us, c.follow_max_dt_us, c.correct_max_dt_us) == (
        10_000, 200_000, 50_000, 200_000)


def test_every_link_time_scales_with_t_p():
    fast = ReceiverConfig().resolve(CB100.link).timing
    paper = ReceiverConfig().resolve(PAPER.link).timing
    assert set(fast) == set(LINK_RULES)
    for k in LINK_RULES:  # t_p 100 µs is 20x shorter than the paper's 2 ms, and so is every time
        assert fast[k] * 20 == paper[k], k
    assert ReceiverConfig(step_us=1234).resolved(CB100.link).step_us == 1234  # set by name: kept
    # a burst is shorter than t_p - guard at every link: it never spans two edges of one level
    r = ReceiverConfig().resolve(CB100.link)
    assert r.timing["burst_us"] < CB100.link.t_p - r.guard_us


def _one_track(width=64, height=64, cx=20, cy=20, r=5):
    label = np.full(width * height, -1, dtype=np.int32)
    coarse = np.zeros((-(-width >> BLOCK_SHIFT)) * (-(-height >> BLOCK_SHIFT)), dtype=np.bool_)
    cw = -(-width >> BLOCK_SHIFT)
    for y in range(height):
        for x in range(width):
            if (x - cx) ** 2 + (y - cy) ** 2 <= r * r:
                label[y * width + x] = 0
                coarse[(y >> BLOCK_SHIFT) * cw + (x >> BLOCK_SHIFT)] = True
    return label, coarse, np.array([float(cx)]), np.array([float(cy)]), np.array([3.0])


@st.composite
def led_streams(draw):
    """Events of a LED at t_p = 100 µs blinking random pulse trains with latency spread (up to
    several t_p: a dark room's slow pixels), dropped and stray events, equal timestamps, random
    chunking."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    L = CB100.link
    n_pulses = draw(st.integers(1, 40))
    gaps = rng.choice([L.t_off, L.t_off + L.B, L.t_off + L.G], size=n_pulses)
    rises = np.cumsum(L.t_on + gaps) + rng.integers(-30, 30, n_pulses)
    falls = rises + L.t_on + rng.integers(-30, 30, n_pulses)
    spread = draw(st.sampled_from([5.0, 20.0, 60.0, 200.0, 500.0]))
    per = draw(st.integers(1, 12))
    t, p = [], []
    for e, pol in ((rises, 1), (falls, 0)):
        tt = np.repeat(e, per) + rng.exponential(spread, e.size * per).astype(np.int64)
        t.append(tt)
        p.append(np.full(tt.size, pol))
    n_noise = draw(st.integers(0, 300))
    t.append(rng.integers(0, int(falls[-1]) + 1000, n_noise))
    p.append(rng.integers(0, 2, n_noise))
    t = np.concatenate(t)
    p = np.concatenate(p)
    if draw(st.booleans()):
        t = (t // 10) * 10  # coarse timestamps: many equal times
    order = np.argsort(t, kind="stable")
    ev = np.empty(t.size, dtype=EVENT_DTYPE)
    ev["t"], ev["p"] = t[order], p[order]
    ev["x"] = 20 + rng.integers(-3, 4, t.size)
    ev["y"] = 20 + rng.integers(-3, 4, t.size)
    keep = rng.random(t.size) >= draw(st.sampled_from([0.0, 0.2, 0.6]))
    cuts = np.sort(rng.integers(0, t.size + 1, draw(st.integers(0, 6))))
    # the burst window: the link's (0.4 t_on), or one set by name as long as several pulses (the
    # paper's fixed 400 µs, which made edges out of order at t_p 200 µs)
    burst_us = draw(st.sampled_from([None, 100, 400, 1000]))
    return ev, keep, cuts, burst_us


@settings(max_examples=150, deadline=None)
@given(led_streams())
def test_edges_strictly_increase_at_t_p_100us(stream):
    ev, keep, cuts, burst_us = stream
    cfg = ReceiverConfig(width=64, height=64, burst_us=burst_us).resolved(CB100.link)
    r = cfg.resolve(CB100.link)
    prm = PulseParams(64, cfg.burst_us, cfg.burst_min, cfg.burst_strong_min, r.link.t_on, r.link.t_p, r.guard_us,
                      r.good_us).kernel_params()
    label, coarse, cx, cy, off = _one_track()
    state = new_state(1)
    times, levels = [], []
    for a, b in zip(np.concatenate(([0], cuts)), np.concatenate((cuts, [ev.size]))):
        _, t, lv = extract_edges(ev[a:b], keep[a:b], coarse, label, state, cx, cy, off, prm)
        times.append(t)
        levels.append(lv)
    t, lv = np.concatenate(times), np.concatenate(levels)
    assert np.all(np.diff(t) > 0), t
    assert np.all(lv[1:] != lv[:-1])  # levels alternate (a missed edge is inserted)


def test_receiver_decodes_at_t_p_100us():
    """The whole receiver at t_p = 100 µs (the paper's defaults scaled by the link): a mode-1 value
    on four LEDs comes out ok, with no copy rejected for out-of-order edges."""
    trs = [messages.mode1_value(CB100, "gyroscope", "x", 0.258)]
    ev = render(build_timeline(CB100, trs).edges, [(400, 300), (480, 300), (400, 380), (470, 390)], seed=3,
                latency_us=8.0, t_end=60_000)
    rx = Receiver(CB100, ReceiverConfig())
    out = rx.feed(ev) + rx.flush()
    assert rx.cfg.step_us == CB100.link.B // 2
    ok = [m for m in out if m.status == "ok" and m.kind == "voted"]
    assert ok and ok[0].text == "gyroscope x = 0.258"
    assert not [m for m in out if m.reason and "not increasing" in m.reason]


def _dark_room_pulses(t_p: int, n: int, seed: int = 0):
    """A LED in a dark room at a short t_p: its bright centre pixels follow each edge (ON events
    through the ON half, OFF events after a fall), while the dim rim pixels keep decaying after a
    fall, OFF events for longer than t_p, amid the next pulse's ON events (what the simulator's
    indoor-dark does at t_p 500 µs: issue 14, LOW_BATTERY read as GPS_FIX_ACQUIRED)."""
    rng = np.random.default_rng(seed)
    t_on = t_p // 2
    rises = 1000 + t_p * np.arange(n)
    t, p, x, y = [], [], [], []

    def add(t0, t1, rate_per_25us, pol, radius):
        k = rng.poisson(rate_per_25us * (t1 - t0) / 25)
        t.append(rng.integers(t0, t1, k))
        p.append(np.full(k, pol))
        ang = rng.random(k) * 2 * np.pi
        x.append(np.round(20 + radius * np.cos(ang)).astype(int))
        y.append(np.round(20 + radius * np.sin(ang)).astype(int))

    for r in rises:
        add(r + 10, r + 100, 16, 1, 1.0)  # the centre's rise
        add(r + 100, r + t_on, 10, 1, 1.5)  # ... still rising (slow photoreceptor)
        add(r + t_on + 10, r + t_on + 120, 10, 0, 1.0)  # the centre's fall
        add(r + t_on + 20, r + t_on + t_p + t_on, 3, 0, 4.0)  # the rim's slow decay, through the next pulse
    t = np.concatenate(t)
    order = np.argsort(t, kind="stable")
    ev = np.empty(t.size, dtype=EVENT_DTYPE)
    ev["t"], ev["p"] = t[order], np.concatenate(p)[order]
    ev["x"], ev["y"] = np.concatenate(x)[order], np.concatenate(y)[order]
    return ev, rises


def test_a_dark_rooms_slow_rim_does_not_split_pulses():
    """A burst of the other polarity counts only while it outnumbers the current level's events:
    the rim's decay (OFF amid ON) splits no pulse, so no symbol gains pulses (a wrong ok before)."""
    cb = load_codebook(FAST / "paper-90-tp500us.yaml")
    cfg = ReceiverConfig(width=64, height=64).resolved(cb.link)
    r = cfg.resolve(cb.link)
    prm = PulseParams(64, cfg.burst_us, cfg.burst_min, cfg.burst_strong_min, r.link.t_on, r.link.t_p, r.guard_us,
                      r.good_us).kernel_params()
    label, coarse, cx, cy, off = _one_track()
    ev, rises = _dark_room_pulses(cb.link.t_p, 15)
    _, t, lv = extract_edges(ev, np.ones(ev.size, dtype=bool), coarse, label, new_state(1), cx, cy, off, prm)
    assert t.size == 2 * rises.size, np.diff(t).tolist()
    assert np.all(np.abs(t[0::2] - rises) < 100) and np.all(lv[0::2] == 1)


def test_a_leds_symbol_tails_do_not_sweep_its_own_pixel():
    """The sweep rule's repeats (sweeps.py) at t_p 100 µs: after a symbol's last fall the LED is dark
    and the late OFF events of its bright pixel (spread by the sensor's latency) can pause longer
    than ``sweep_us`` (25 µs here), so each symbol's tail holds one OFF repeat. Paired across the
    symbol between them (the pixel alternated ON/OFF all through it), two such tails made a "sweep"
    with a period of one symbol: the pixel was swept for two symbols and the LED's falls were lost
    (UAV 20 m, tuning seed 5001, LED 1's pixel (684, 364) at 11.8-12.4 ms). A polarity change now
    forgets the last repeat: only a pixel that repeats one polarity with no change between (a
    blade edge whose reverse never fires) is swept."""
    rx = Receiver(CB100, ReceiverConfig())
    sweep_us, hold_us = rx.sweeps.sweep_us, rx.sweeps.hold_max_us
    assert sweep_us == 25 and hold_us >= 2_000  # from the link: 0.5 min(t_on, t_off); t_off + (G + G_T) / 2
    ts, ps = [], []
    for s in range(3):  # three symbols of 6 pulses, 1.1 ms apart (t_on = t_off = 50 µs)
        t0 = 10_000 + 1_100 * s
        for j in range(6):
            ts += [t0 + 100 * j + d for d in (0, 4, 9)]; ps += [1, 1, 1]
            ts += [t0 + 100 * j + 50 + d for d in (0, 6, 13)]; ps += [0, 0, 0]
        tail = t0 + 550 + 13
        ts += [tail + 40]; ps += [0]  # the slow tail: a late OFF event after a pause of 40 µs (> sweep_us)
    ev = np.zeros(len(ts), dtype=EVENT_DTYPE)
    ev["x"], ev["y"], ev["t"], ev["p"] = 3, 3, ts, ps
    clutter = SweepMask(8, 8, sweep_us, hold_us).run(ev, np.ones(ev.size, dtype=bool))
    third = ev["t"] >= 10_000 + 2 * 1_100
    assert not clutter[third & (ev["t"] < 10_000 + 2 * 1_100 + 550)].any()  # the third symbol's pulses kept
    # the same pixel repeating OFF with nothing between (a blade edge whose reverse never fires) is swept
    off = np.zeros(6, dtype=EVENT_DTYPE)
    off["x"], off["y"], off["t"], off["p"] = 1, 1, [0, 300, 600, 900, 1_200, 1_500], 0
    assert SweepMask(8, 8, sweep_us, hold_us).run(off, np.ones(6, dtype=bool))[2:].all()
