"""The sweep rule (host/receiver/sweeps.py) inside the filter's pass, on the filter's pixel rows
(``filters.filter_and_sweep``), marks exactly the events that the rule on a table of its own
(``SweepMask.run`` after ``filter_events``) marks: in one band or several, in any chunking, across a
rebase of the rule's times. No timing here (speed: docs/results/measured.md, issue 17's branch speed3 row)."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
from hypothesis import given, settings, strategies as st

from npulse.host.events.dtype import EVENT_DTYPE
from npulse.host.receiver import ReceiverConfig, sweeps
from npulse.host.receiver.filters import HotPixelCensus, PixelState, filter_and_sweep, filter_events
from npulse.host.receiver.sweeps import NCOL, SweepMask, aligned_rows

POOL = ThreadPoolExecutor(3)


def _events(rng, n, w, h, t0, span_us):
    """Events on few pixels (so runs, changes, sweeps and repeats all happen), some off the sensor."""
    ev = np.empty(n, dtype=EVENT_DTYPE)
    ev["x"] = rng.integers(0, w + 1, n)
    ev["y"] = rng.integers(0, h + 1, n)
    ev["t"] = t0 + np.sort(rng.integers(0, span_us, n))
    ev["p"] = rng.integers(0, 2, n)
    return ev


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31), st.integers(1, 3), st.booleans(), st.sampled_from([0, 150]), st.integers(1, 4))
def test_the_rule_in_the_filter_pass_marks_what_it_marks_alone(seed, bands, repeats, refractory, calls):
    rng = np.random.default_rng(seed)
    w, h = 5, 6
    cfg = ReceiverConfig(refractory_us=refractory, highpass_us=3000, highpass_min_us=200, neighbour_us=2000)
    ref_px, px = PixelState(w, h), PixelState(w, h, NCOL)
    ref_hot, hot = HotPixelCensus(ref_px, 10**12, 20.0, 10**9), HotPixelCensus(px, 10**12, 20.0, 10**9)
    alone = SweepMask(w, h, 500, 20_000, repeats)
    fused = SweepMask(w, h, 500, 20_000, repeats, rows=px.rows)
    t0 = 0
    for c in range(calls):
        ev = _events(rng, int(rng.integers(1, 300)), w, h, t0, 30_000)
        t0 = int(ev["t"][-1]) + int(rng.integers(0, 3)) * 120_000
        keep_raw, keep_det, outside = filter_events(ev, ref_px, cfg, ref_hot)
        want = keep_raw & ~alone.run(ev, keep_raw)
        got_raw, got_det, got_edge, got_out = filter_and_sweep(ev, px, cfg, hot, POOL, bands, sweep=fused)
        assert np.array_equal(got_raw, keep_raw) and np.array_equal(got_det, keep_det) and got_out == outside
        assert np.array_equal(got_edge, want)
    assert fused.swept_events == alone.swept_events
    assert np.array_equal(px.rows[:, :4], ref_px.rows)


def test_the_rule_in_the_filter_pass_survives_a_rebase(monkeypatch):
    """The rule's times are rebased (``REBASE_AFTER``, made small here): the fused rule and the rule
    alone still agree on every event, and blades are still marked after the rebase."""
    monkeypatch.setattr(sweeps, "REBASE_AFTER", 40_000)
    w, h = 4, 4
    cfg = ReceiverConfig(refractory_us=0, highpass_us=3000, highpass_min_us=200, neighbour_us=2000)
    ref_px, px = PixelState(w, h), PixelState(w, h, NCOL)
    ref_hot, hot = HotPixelCensus(ref_px, 10**12, 20.0, 10**9), HotPixelCensus(px, 10**12, 20.0, 10**9)
    alone, fused = SweepMask(w, h, 500, 20_000), SweepMask(w, h, 500, 20_000, rows=px.rows)
    marked = 0
    for t0 in range(0, 200_000, 5_000):  # a blade on pixel (1, 1): OFF, ON 300 µs later, every 5 ms
        ev = np.zeros(3, dtype=EVENT_DTYPE)
        ev["x"], ev["y"], ev["t"], ev["p"] = [1, 1, 2], [1, 1, 2], [t0, t0 + 300, t0 + 400], [0, 1, 1]
        keep_raw, _, _ = filter_events(ev, ref_px, cfg, ref_hot)
        clutter = alone.run(ev, keep_raw)
        _, _, edge, _ = filter_and_sweep(ev, px, cfg, hot, sweep=fused)
        assert np.array_equal(edge, keep_raw & ~clutter)
        marked += int(clutter.sum())
    assert fused.base > 0 and marked >= 70  # rebased, and the blade's pixel swept throughout


def test_pixel_rows_start_on_a_cache_line():
    for n, c in ((7, 4), (13, 8), (921_600, 8)):
        rows = aligned_rows(n, c)
        assert rows.shape == (n, c) and rows.dtype == np.int32 and rows.ctypes.data % 64 == 0 and not rows.any()
    assert PixelState(33, 17, NCOL).rows.ctypes.data % 64 == 0
