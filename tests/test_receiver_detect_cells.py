"""The detection stage's histogram bookkeeping without sorts (host/receiver/detect.py): a step's
touched cells and counts (``_step_cells``) and the window's live cells (``_union_sorted``) are
what ``np.unique`` gives; the sliding histogram equals one built from the window's events."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings, strategies as st

from npulse.host.events.dtype import EVENT_DTYPE
from npulse.host.receiver import ReceiverConfig
from npulse.host.receiver.detect import DetectStage, _step_cells, _union_sorted, histogram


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
    scratch = np.zeros(w * h, dtype=np.int64)
    parts = []
    for _ in range(3):
        ev = _det(rng, int(rng.integers(0, n + 1)), W, H)
        cells, counts = _step_cells(ev["x"], ev["y"], bin_px, w, scratch)
        k = (ev["y"].astype(np.int64) // bin_px) * w + ev["x"].astype(np.int64) // bin_px
        want_cells, want_counts = np.unique(k, return_counts=True)
        order = np.argsort(cells)
        assert np.array_equal(cells[order], want_cells) and np.array_equal(counts[order], want_counts)
        assert not scratch.any()
        parts.append(cells)
    live = _union_sorted(tuple(parts), scratch)
    assert np.array_equal(live, np.unique(np.concatenate(parts))) and not scratch.any()


def test_the_sliding_histogram_is_the_windows():
    rng = np.random.default_rng(3)
    cfg = ReceiverConfig().detect
    stage = DetectStage(cfg, 64, 48, 4)
    steps = [_det(rng, int(rng.integers(0, 300)), 64, 48) for _ in range(9)]
    for i, ev in enumerate(steps):
        stage.run(ev)
        window = np.concatenate(steps[max(0, i - 3):i + 1])
        assert np.array_equal(stage.hist, histogram(window["x"], window["y"], 64, 48, cfg.bin_px))
