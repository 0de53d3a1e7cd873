"""The filter kernel for one band over the whole sensor with the sweep rule (``filters._filter_whole``,
what ``filter_step`` runs with one worker) gives exactly what the general band kernel
(``filters._filter_band`` with ``y0 = 0``, ``y1 = height``) gives: the masks, the detection
indices, the count outside the sensor and every column of the pixel state, with hot pixels,
refractory, events off the sensor, across calls (the hot pixels flagged in the counts,
``PixelState.mark_hot``, for the whole-sensor kernel; the bit mask for the band kernel). No timing here
(speed: docs/results/measured.md, issue 17's branch speed fourth-pass row)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings, strategies as st

from npulse.host.events.dtype import EVENT_DTYPE
from npulse.host.receiver import ReceiverConfig
from npulse.host.receiver import filters
from npulse.host.receiver.filters import HotPixelCensus, PixelState, filter_params
from npulse.host.receiver.sweeps import NCOL, SweepMask


def _events(rng, n, w, h, t0, span_us):
    ev = np.empty(n, dtype=EVENT_DTYPE)
    ev["x"] = rng.integers(0, w + 2, n)  # some off the sensor (x >= w, y >= h)
    ev["y"] = rng.integers(0, h + 2, n)
    ev["t"] = t0 + np.sort(rng.integers(0, span_us, n))
    ev["p"] = rng.integers(0, 2, n)
    return ev


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31), st.booleans(), st.sampled_from([0, 150]), st.integers(1, 4), st.booleans())
def test_whole_sensor_kernel_equals_the_band_kernel(seed, repeats, refractory, calls, hot_pixels):
    rng = np.random.default_rng(seed)
    w, h = 5, 4
    cfg = ReceiverConfig(refractory_us=refractory, highpass_us=3000, highpass_min_us=200, neighbour_us=2000)
    prm = filter_params(cfg, w, h)
    a, b = PixelState(w, h, NCOL), PixelState(w, h, NCOL)
    sa = SweepMask(w, h, 500, 20_000, repeats, rows=a.rows)
    sb = SweepMask(w, h, 500, 20_000, repeats, rows=b.rows)
    hot = HotPixelCensus(a, 10**12, 20.0, 10**9)
    if hot_pixels:
        hot.mask[rng.integers(0, w * h, 3)] = True
        hot.bits = np.packbits(hot.mask, bitorder="little")
    no_halo = np.zeros((1, 4), dtype=np.int32)
    t0 = 0
    for _ in range(calls):
        ev = _events(rng, int(rng.integers(1, 400)), w, h, t0, 30_000)
        t0 = int(ev["t"][-1]) + int(rng.integers(0, 3)) * 50_000
        n = ev.size
        for px in (a, b):
            px.rebase(int(ev["t"][0]))
        wa, wb = sa.prepare(int(ev["t"][0]), int(ev["t"][-1])), sb.prepare(int(ev["t"][0]), int(ev["t"][-1]))
        raw_a, edge_a, idx_a = np.ones(n, bool), np.ones(n, bool), np.full(n, -1, np.int64)
        raw_b, edge_b, idx_b = np.zeros(n, bool), np.zeros(n, bool), np.full(n, -1, np.int64)
        a.mark_hot(hot.bits)  # what filter_step does before the whole-sensor kernel: HOT_FLAG in the counts
        out_a, m_a = filters._filter_whole(ev, a.base, prm, a.rows.reshape(-1), raw_a, idx_a, wa, edge_a)
        out_b, m_b = filters._filter_band(ev, b.base, prm, hot.bits, b.rows, b.rows.reshape(-1), 0, h, no_halo,
                                          no_halo, raw_b, idx_b, wb, edge_b)
        assert (out_a, m_a) == (out_b, m_b)
        assert np.array_equal(raw_a, raw_b) and np.array_equal(edge_a, edge_b)
        assert np.array_equal(idx_a[:m_a], idx_b[:m_b])
        assert np.array_equal(a.rows[:, [0, 1, 2, 4, 5, 6, 7]], b.rows[:, [0, 1, 2, 4, 5, 6, 7]])
        assert np.array_equal(a.counts, b.counts)
        assert np.array_equal(a.rows[:, 3] < 0, hot.mask)  # the flag: exactly the masked pixels
    assert out_a >= 0


def test_filter_step_uses_the_whole_sensor_kernel_for_one_band(monkeypatch):
    """One band with a sweep rule runs ``_filter_whole``; several bands the band kernel (the
    dispatch this file's equality is about)."""
    calls = []
    real = filters._filter_whole
    monkeypatch.setitem(filters.filter_step.__globals__, "_filter_whole",
                        lambda *a: calls.append(1) or real(*a))
    w, h = 6, 6
    cfg = ReceiverConfig(highpass_us=3000, highpass_min_us=200, neighbour_us=2000)
    px = PixelState(w, h, NCOL)
    sweep = SweepMask(w, h, 500, 20_000, rows=px.rows)
    ev = _events(np.random.default_rng(1), 50, w, h, 0, 10_000)
    filters.filter_step(ev, px, cfg, HotPixelCensus(px, 10**12, 20.0, 10**9), sweep=sweep)
    assert calls == [1]


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2**31))
def test_hot_flags_follow_the_census_across_periods(seed):
    """Through census periods in which pixels become hot, ``filter_step``'s whole-sensor kernel
    (hot pixels flagged in the counts, re-marked after each census) gives what the band kernel
    (the census' bit mask) gives: masks, detection indices, pixel state and census masks."""
    from concurrent.futures import ThreadPoolExecutor

    rng = np.random.default_rng(seed)
    w, h = 6, 5
    cfg = ReceiverConfig(refractory_us=0, highpass_us=3000, highpass_min_us=200, neighbour_us=2000)
    sides = []
    for _ in range(2):
        px = PixelState(w, h, NCOL)
        sides.append((px, SweepMask(w, h, 500, 20_000, rows=px.rows), HotPixelCensus(px, 10_000, 3.0, 15)))
    hot_px = rng.integers(0, w * h, 1)
    t0, masked = 0, 0
    with ThreadPoolExecutor(1) as pool:
        for k in range(12):
            ev = _events(rng, int(rng.integers(10, 80)), w, h, t0, 4000)
            n_hot = int(rng.integers(30, 60))  # a pixel firing far more than their neighbours
            extra = np.empty(n_hot, dtype=EVENT_DTYPE)
            k_hot = rng.choice(hot_px, n_hot)
            extra["x"], extra["y"] = k_hot % w, k_hot // w
            extra["t"], extra["p"] = t0 + rng.integers(0, 4000, n_hot), rng.integers(0, 2, n_hot)
            ev = np.concatenate([ev, extra])
            ev = ev[np.argsort(ev["t"], kind="stable")]
            got = []
            for i, (px, sw, hot) in enumerate(sides):
                hot.tick(t0)
                got.append(filters.filter_step(ev, px, cfg, hot, pool if i else None, 2 if i else 1, sweep=sw))
            (ra, da, ea, oa), (rb, db, eb, ob) = got
            assert oa == ob and np.array_equal(ra, rb) and np.array_equal(ea, eb) and np.array_equal(da, db)
            a, b = sides[0][0], sides[1][0]
            assert np.array_equal(a.counts, b.counts)
            assert np.array_equal(a.rows[:, [0, 1, 2, 4, 5, 6, 7]], b.rows[:, [0, 1, 2, 4, 5, 6, 7]])
            assert np.array_equal(sides[0][2].mask, sides[1][2].mask)
            masked = max(masked, sides[0][2].masked_total)
            t0 += 5000
    assert masked > 0  # the census did mask pixels: the flags were set, and used
