"""The detection stage's histogram bookkeeping without sorts (host/receiver/detect.py): a step's
touched cells, counts and time sums (``_step_cells``) and the window's live cells (``_union``) are
what ``np.unique`` gives; the sliding histogram equals one built from the window's events."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings, strategies as st

from npulse.host.events.dtype import EVENT_DTYPE
from npulse.host.receiver import ReceiverConfig
from npulse.host.receiver.detect import (DetectStage, _components, _components_dense, _step_cells, _union,
                                         detect_grid, histogram)


def _det(rng, n, w, h):
    ev = np.zeros(n, dtype=EVENT_DTYPE)
    ev["x"], ev["y"] = rng.integers(0, w, n), rng.integers(0, h, n)
    return ev


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31), st.integers(0, 400), st.sampled_from([1, 2, 3]))
def test_step_cells_and_live_cells_are_what_unique_gives(seed, n, bin_px):
    rng = np.random.default_rng(seed)
    W, H = 23, 17
    w, h = -(-W // bin_px), -(-H // bin_px)
    scratch = np.zeros(w * h, dtype=np.int32)
    parts = []
    for _ in range(3):
        ev = _det(rng, int(rng.integers(0, n + 1)), W, H)
        ev["t"] = rng.integers(0, 5000, ev.size)
        cells, counts, sums = _step_cells(ev["x"], ev["y"], ev["t"], 0, bin_px, w, scratch)
        k = (ev["y"].astype(np.int64) // bin_px) * w + ev["x"].astype(np.int64) // bin_px
        want_cells, want_counts = np.unique(k, return_counts=True)
        order = np.argsort(cells)
        assert np.array_equal(cells[order], want_cells) and np.array_equal(counts[order], want_counts)
        assert np.array_equal(sums[order], np.bincount(np.searchsorted(want_cells, k), weights=ev["t"],
                                                       minlength=want_cells.size))
        assert not scratch.any()
        parts.append(cells)
    live = _union(tuple(parts), scratch)
    assert np.array_equal(np.sort(live), np.unique(np.concatenate(parts))) and not scratch.any()


def test_the_sliding_histogram_is_the_windows():
    rng = np.random.default_rng(3)
    cfg = ReceiverConfig().detect
    stage = DetectStage(cfg, 64, 48, 4)
    steps = [_det(rng, int(rng.integers(0, 300)), 64, 48) for _ in range(9)]
    for i, ev in enumerate(steps):
        stage.run(ev)
        window = np.concatenate(steps[max(0, i - 3):i + 1])
        assert np.array_equal(stage.hist, histogram(window["x"], window["y"], 64, 48, cfg.bin_px))


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31), st.floats(0.05, 0.7), st.integers(1, 3))
def test_components_found_by_index_are_those_found_by_search(seed, density, tau):
    """``_components_dense`` (neighbours looked up in a zeroed index image) labels every cell as
    ``_components`` (binary search) does; detect_grid gives the same clusters either way."""
    rng = np.random.default_rng(seed)
    h, w = 13, 19
    H = (rng.random((h, w)) < density) * rng.integers(1, 6, (h, w))
    cells = np.flatnonzero(H.ravel() >= tau)
    index = np.zeros(h * w, dtype=np.int32)
    assert np.array_equal(_components_dense(cells, w, index), _components(cells, w)) and not index.any()
    live = np.flatnonzero(H.ravel())
    assert detect_grid(H, 2, tau, 2, cells=live, index=index) == detect_grid(H, 2, tau, 2, cells=live)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31), st.integers(0, 60), st.integers(1, 3), st.integers(1, 8))
def test_cluster_moments_are_numpys_floats(seed, m, bin_px, min_events):
    """The numba moments give exactly (bit for bit) the clusters numpy's bincounts give."""
    from npulse.host.receiver.detect import _clusters_from_cells, _clusters_from_cells_numpy

    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 6))
    ys, xs = rng.integers(0, 500, m), rng.integers(0, 900, m)
    counts = rng.integers(1, 40, m).astype(float)
    labels = rng.integers(1, n + 1, m)
    got = _clusters_from_cells(ys, xs, counts, labels, n, bin_px, min_events)
    want = _clusters_from_cells_numpy(ys, xs, counts, labels, n, bin_px, min_events)
    assert [(c.x, c.y, c.weight, c.radius) for c in got] == [(c.x, c.y, c.weight, c.radius) for c in want]


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31), st.floats(0.05, 0.7), st.integers(1, 4), st.integers(1, 8))
def test_fused_grid_kernel_gives_the_numpy_path_clusters(seed, density, tau, min_events):
    """``detect_grid`` with ``cells`` and ``index`` (the receiver's path: ``_grid_moments``, one
    kernel) gives the clusters of the numpy path, for live cells in any order (the receiver's come
    in the order first met) and the receiver's int32 histogram; the index is left zero."""
    rng = np.random.default_rng(seed)
    h, w = 17, 23
    H = ((rng.random((h, w)) < density) * rng.integers(1, 9, (h, w))).astype(np.int32)
    live = rng.permutation(np.flatnonzero(H.ravel()))
    index = np.zeros(h * w, dtype=np.int32)
    fused = detect_grid(H, 4, tau, min_events, cells=live, index=index)
    assert fused == detect_grid(H, 4, tau, min_events, cells=live) and not index.any()
    assert fused == detect_grid(H, 4, tau, min_events)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31), st.integers(1, 6))
def test_a_clusters_time_is_its_events_mean_time(seed, steps):
    """``Cluster.t_us``: the mean time of the window's events at the cluster (DetectStage's time
    histogram), for a LED blob whose events come at random times over a few steps; the count and
    time histograms go back to zero when every step has left the window."""
    rng = np.random.default_rng(seed)
    cfg = ReceiverConfig().detect
    stage = DetectStage(cfg, 64, 48, 4)
    times = []
    clusters = []
    for k in range(steps):
        n = int(rng.integers(20, 60))
        ev = np.zeros(n, dtype=EVENT_DTYPE)
        ev["x"] = rng.integers(30, 32, n)
        ev["y"] = rng.integers(20, 22, n)
        ev["t"] = np.sort(rng.integers(k * 5000, (k + 1) * 5000, n)) + 10**9
        times.append(ev["t"])
        clusters, _ = stage.run(ev)
    window = np.concatenate(times[-4:])
    assert len(clusters) == 1
    assert abs(clusters[0].t_us - window.mean()) < 1e-3
    for _ in range(4):
        stage.run(np.zeros(0, dtype=EVENT_DTYPE))
    assert not stage.hist.any() and not stage.hist_t.any()
