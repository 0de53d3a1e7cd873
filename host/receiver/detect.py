"""LED detection on an event histogram (Sect. II-B): H(x, y) over the last window, threshold tau,
then clustering — a grid / connected-components path, or DBSCAN as in the paper."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

from npulse.host.events.dtype import concat_events


@dataclass(frozen=True)
class Cluster:
    x: float  # weighted centre, px
    y: float
    weight: int  # events in the cluster
    radius: float  # weighted RMS radius, px
    t_us: float | None = None  # mean time of its events (DetectStage: the window's cells about its centre); None: unknown


def led_sized(clusters: list[Cluster], max_radius_px: float | None) -> list[Cluster]:
    """The clusters no wider than a LED can be (RMS radius <= ``max_radius_px``; None: all)."""
    if max_radius_px is None:
        return clusters
    return [c for c in clusters if c.radius <= max_radius_px]


def histogram(x: np.ndarray, y: np.ndarray, width: int, height: int, bin_px: int = 1) -> np.ndarray:
    """H(x, y): event count per cell of ``bin_px`` x ``bin_px`` pixels (polarity ignored)."""
    w, h = -(-width // bin_px), -(-height // bin_px)
    k = (y.astype(np.int64) // bin_px) * w + (x.astype(np.int64) // bin_px)
    return np.bincount(k, minlength=w * h)[: w * h].reshape(h, w)


@njit(cache=True, nogil=True)
def _cluster_moments(ys, xs, counts, labels, n, bin_px, min_events):
    """Per label 1..n with at least ``min_events``: (label, weighted centre x, y, weight, RMS
    radius), in label order; the sums are accumulated in cell order, as ``np.bincount`` does, and
    each term is rounded as ``_clusters_from_cells`` rounds it (the same floats)."""
    w = np.zeros(n + 1)
    sx, sy, sxx, syy = np.zeros(n + 1), np.zeros(n + 1), np.zeros(n + 1), np.zeros(n + 1)
    for i in range(labels.size):
        lab, c = labels[i], counts[i]
        cx = (xs[i] + 0.5) * bin_px - 0.5
        cy = (ys[i] + 0.5) * bin_px - 0.5
        wx, wy = c * cx, c * cy
        w[lab] += c
        sx[lab] += wx
        sy[lab] += wy
        sxx[lab] += wx * cx
        syy[lab] += wy * cy
    out_lab = np.empty(n, dtype=np.int64)
    out = np.empty((n, 4))
    m = 0
    for lab in range(1, n + 1):
        if w[lab] >= min_events:
            mx, my = sx[lab] / w[lab], sy[lab] / w[lab]
            var = max(sxx[lab] / w[lab] - mx * mx + syy[lab] / w[lab] - my * my, 0.0)
            out_lab[m] = lab
            out[m, 0], out[m, 1], out[m, 2], out[m, 3] = mx, my, w[lab], np.sqrt(var)
            m += 1
    return out_lab[:m], out[:m]


def _clusters_from_cells(ys, xs, counts, labels, n, bin_px, min_events) -> list[Cluster]:
    """Weighted centre and spread per label (cell coordinates -> pixel centres)."""
    _, mom = _cluster_moments(np.ascontiguousarray(ys, dtype=np.int64), np.ascontiguousarray(xs, dtype=np.int64),
                              np.ascontiguousarray(counts, dtype=np.float64), np.ascontiguousarray(labels, dtype=np.int64),
                              int(n), float(bin_px), float(min_events))
    return [Cluster(float(r[0]), float(r[1]), int(r[2]), float(r[3])) for r in mom.tolist()]


def _clusters_from_cells_numpy(ys, xs, counts, labels, n, bin_px, min_events) -> list[Cluster]:
    """``_clusters_from_cells`` with numpy's ``bincount`` (the reference for the kernel's floats)."""
    cx = (xs + 0.5) * bin_px - 0.5
    cy = (ys + 0.5) * bin_px - 0.5
    out = []
    w = np.bincount(labels, weights=counts, minlength=n + 1)
    sx = np.bincount(labels, weights=counts * cx, minlength=n + 1)
    sy = np.bincount(labels, weights=counts * cy, minlength=n + 1)
    sxx = np.bincount(labels, weights=counts * cx * cx, minlength=n + 1)
    syy = np.bincount(labels, weights=counts * cy * cy, minlength=n + 1)
    for lab in (np.flatnonzero(w[1:] >= min_events) + 1).tolist():  # the labels with enough events
        mx, my = sx[lab] / w[lab], sy[lab] / w[lab]
        var = max(sxx[lab] / w[lab] - mx * mx + syy[lab] / w[lab] - my * my, 0.0)
        out.append(Cluster(float(mx), float(my), int(w[lab]), float(np.sqrt(var))))
    return out


def detect_grid(H: np.ndarray, bin_px: int, tau: int, min_events: int, cells: np.ndarray | None = None,
                index: np.ndarray | None = None) -> list[Cluster]:
    """Cells with H >= tau, 8-connected components, weighted centres.

    ``cells`` (optional): linear indices of the only cells that can be non-zero, so a sparse
    histogram is scanned in O(len(cells)) instead of O(size of H). ``index`` (optional): an int32
    array of H's size, zero (and left zero): the components find a cell's neighbours in it in O(1)
    (``_components_dense``) instead of by a binary search; the labels are the same."""
    h, w = H.shape
    flat = H.ravel()
    if cells is not None and index is not None:  # the receiver's path: one kernel, the same floats
        _, mom = _grid_moments(flat, cells, tau, w, index, float(bin_px), float(min_events))
        return [Cluster(float(r[0]), float(r[1]), int(r[2]), float(r[3])) for r in mom.tolist()]
    if cells is None:
        cells = np.flatnonzero(flat >= tau)
    else:
        cells = cells[flat[cells] >= tau]
    if cells.size == 0:
        return []
    cells = np.sort(cells)
    labels = _components(cells, w) if index is None else _components_dense(cells, w, index)
    n = int(labels.max())
    ys, xs = np.divmod(cells, w)
    return _clusters_from_cells(ys, xs, flat[cells].astype(float), labels, n, bin_px, min_events)


@njit(cache=True, nogil=True)
def _find(parent, i):
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@njit(cache=True, nogil=True)
def _labels(parent):
    """Component labels 1..n from a union-find forest whose roots are each set's smallest index, in
    the order of the roots (a root comes before its members)."""
    m = parent.size
    labels = np.zeros(m, dtype=np.int64)
    n = 0
    for i in range(m):
        r = _find(parent, i)
        if r == i:
            n += 1
            labels[i] = n
        else:
            labels[i] = labels[r]
    return labels


@njit(cache=True, nogil=True)
def _components(cells, w):
    """8-connected component labels (1..n) of sorted linear cell indices, by union-find."""
    m = cells.size
    parent = np.arange(m)
    for i in range(m):
        c = cells[i]
        x = c % w
        for d in (-w - 1, -w, -w + 1, -1):
            nb = c + d
            dx = (nb % w) - x
            if nb < 0 or dx > 1 or dx < -1:
                continue
            j = np.searchsorted(cells, nb)
            if j < m and cells[j] == nb:
                a, b = _find(parent, i), _find(parent, j)
                if a != b:
                    parent[max(a, b)] = min(a, b)
    return _labels(parent)


@njit(cache=True, nogil=True)
def _components_dense(cells, w, index):
    """``_components`` with each cell's position found in ``index`` (int32, one per histogram cell,
    zero before and after: position + 1 while running): the same unions in the same order, so the
    same labels."""
    m = cells.size
    for i in range(m):
        index[cells[i]] = i + 1
    parent = np.arange(m)
    for i in range(m):
        c = cells[i]
        x = c % w
        for d in (-w - 1, -w, -w + 1, -1):
            nb = c + d
            dx = (nb % w) - x
            if nb < 0 or dx > 1 or dx < -1:
                continue
            j = np.int64(index[nb]) - 1
            if j >= 0:
                a, b = _find(parent, i), _find(parent, j)
                if a != b:
                    parent[max(a, b)] = min(a, b)
    for i in range(m):
        index[cells[i]] = 0
    return _labels(parent)


def dbscan(points: np.ndarray, eps: float, min_samples: int) -> np.ndarray:
    """DBSCAN labels (-1 = noise, 0.. = cluster) for points of shape (n, 2)."""
    n = len(points)
    labels = np.full(n, -1, dtype=np.int64)
    if n == 0:
        return labels
    tree = cKDTree(points)
    neigh = tree.query_ball_point(points, eps)
    core = np.array([len(nb) >= min_samples for nb in neigh])
    cluster = 0
    for i in range(n):
        if labels[i] != -1 or not core[i]:
            continue
        labels[i] = cluster
        stack = [i]
        while stack:
            j = stack.pop()
            if not core[j]:
                continue
            for k in neigh[j]:
                if labels[k] == -1:
                    labels[k] = cluster
                    stack.append(k)
        cluster += 1
    return labels


def detect_dbscan(H: np.ndarray, bin_px: int, tau: int, min_events: int, eps_px: float,
                  min_samples: int, cells: np.ndarray | None = None) -> list[Cluster]:
    """Cells with H >= tau clustered by DBSCAN on their pixel coordinates."""
    flat = H.ravel()
    cells = np.flatnonzero(flat >= tau) if cells is None else np.sort(cells[flat[cells] >= tau])
    if cells.size == 0:
        return []
    ys, xs = np.divmod(cells, H.shape[1])
    pts = np.column_stack(((xs + 0.5) * bin_px, (ys + 0.5) * bin_px))
    lab = dbscan(pts, eps_px, min_samples)
    keep = lab >= 0
    return _clusters_from_cells(ys[keep], xs[keep], H[ys[keep], xs[keep]].astype(float), lab[keep] + 1,
                                int(lab.max()) + 1 if keep.any() else 0, bin_px, min_events)


# -- the detector registry ---------------------------------------------------------------------
# A detector factory takes (DetectConfig, width, height) and returns a Detector: ``detect(hist, cells,
# window_events) -> list[Cluster]`` on the sliding histogram (``hist``, its possibly non-zero cells:
# each once, in no order) or on the window's events. Modules outside the receiver register theirs on import; PLUGINS names
# the module that registers a detector the receiver does not import itself (no import loop: the
# receiver never imports them by name in code).
DETECTORS: dict = {}
PLUGINS = {"pointnet": "npulse.host.learn.detector"}


class DetectorError(ValueError):
    pass


def register_detector(name: str, factory, needs_events: bool = False) -> None:
    """Make ``name`` selectable as ``ReceiverConfig.detector``; ``needs_events``: it reads the
    window's events (else only the histogram)."""
    DETECTORS[name] = (factory, needs_events)


def detector_names() -> tuple[str, ...]:
    return tuple(sorted(set(DETECTORS) | set(PLUGINS)))


def make_detector(cfg, width: int, height: int):
    """(detector, needs_events) for ``cfg.detector`` (a DetectConfig)."""
    if cfg.detector not in DETECTORS and cfg.detector in PLUGINS:
        import importlib

        try:
            importlib.import_module(PLUGINS[cfg.detector])
        except ImportError as exc:
            raise DetectorError(f"the {cfg.detector} detector is not available: {exc}") from None
    if cfg.detector not in DETECTORS:
        raise DetectorError(f"unknown detector {cfg.detector!r} ({', '.join(detector_names())})")
    factory, needs_events = DETECTORS[cfg.detector]
    return factory(cfg, width, height), needs_events


@dataclass(frozen=True)
class GridDetector:
    cfg: object
    index: np.ndarray | None = field(default=None, compare=False, repr=False)  # detect_grid's (zero between calls)

    def detect(self, hist, cells, window_events=None):
        c = self.cfg
        index = self.index if self.index is not None and self.index.size == hist.size else None
        return detect_grid(hist, c.bin_px, c.tau, c.min_cluster_events, cells=cells, index=index)


@dataclass(frozen=True)
class DbscanDetector:
    cfg: object

    def detect(self, hist, cells, window_events=None):
        c = self.cfg
        return detect_dbscan(hist, c.bin_px, c.tau, c.min_cluster_events, c.dbscan_eps_px, c.dbscan_min_samples,
                             cells=cells)


register_detector("grid", lambda cfg, w, h: GridDetector(cfg, np.zeros(-(-w // cfg.bin_px) * -(-h // cfg.bin_px),
                                                                          dtype=np.int32)))
register_detector("dbscan", lambda cfg, w, h: DbscanDetector(cfg))


@njit(cache=True, nogil=True)
def _grid_moments(flat, cells, tau, w, index, bin_px, min_events):
    """``detect_grid`` with ``cells`` and ``index`` in one pass: the cells with ``flat >= tau``,
    sorted, their components (``_components_dense``) and the moments of each (``_cluster_moments``),
    with the same arithmetic as the numpy steps it replaces (no intermediate arrays in Python)."""
    sel = np.empty(cells.size, dtype=np.int64)
    m = 0
    for i in range(cells.size):
        c = cells[i]
        if flat[c] >= tau:
            sel[m] = c
            m += 1
    sel = np.sort(sel[:m])
    if m == 0:
        return np.empty(0, dtype=np.int64), np.empty((0, 4))
    labels = _components_dense(sel, w, index)
    ys = sel // w
    xs = sel - ys * w
    counts = np.empty(m)
    for i in range(m):
        counts[i] = flat[sel[i]]
    return _cluster_moments(ys, xs, counts, labels, labels.max(), bin_px, min_events)


@njit(cache=True, nogil=True)
def _step_cells(x, y, t, t0, bin_px, w, scratch):
    """(cells, counts, time sums) of one step's detection events: each histogram cell they touch once
    (in the order first touched), its count of them and the sum of their times minus ``t0`` (µs, as
    float64: integer sums, exact below 2^53); ``scratch`` (int32, one per cell) is zero before and
    after. What ``np.unique(cell, return_counts=True)`` gives, but for the order, without a sort."""
    n = x.size
    cells = np.empty(n, dtype=np.int64)
    counts = np.zeros(n, dtype=np.int64)
    sums = np.zeros(n)
    m = 0
    for i in range(n):
        c = (np.int64(y[i]) // bin_px) * w + np.int64(x[i]) // bin_px
        if scratch[c] == 0:
            cells[m] = c
            m += 1
            scratch[c] = m
        j = scratch[c] - 1
        counts[j] += 1
        sums[j] += np.float64(t[i] - t0)
    for j in range(m):
        scratch[cells[j]] = 0
    return cells[:m], counts[:m], sums[:m]


@njit(cache=True, nogil=True)
def _cluster_times(hist, hist_t, xs, ys, rs, bin_px):
    """Mean event time (minus the stage's ``t0``) per cluster: over the window's cells whose centre
    lies within max(1.5, 2 r) px of the cluster's centre (its events; ``nan`` where none)."""
    h, w = hist.shape
    out = np.empty(xs.size)
    for k in range(xs.size):
        reach = max(1.5, 2.0 * rs[k])
        c0 = max(0, int(np.floor((xs[k] - reach + 0.5) / bin_px)))
        c1 = min(w - 1, int(np.floor((xs[k] + reach + 0.5) / bin_px)))
        r0 = max(0, int(np.floor((ys[k] - reach + 0.5) / bin_px)))
        r1 = min(h - 1, int(np.floor((ys[k] + reach + 0.5) / bin_px)))
        n = 0.0
        s = 0.0
        for r in range(r0, r1 + 1):
            cy = (r + 0.5) * bin_px - 0.5
            for c in range(c0, c1 + 1):
                cx = (c + 0.5) * bin_px - 0.5
                if hist[r, c] > 0 and (cx - xs[k]) ** 2 + (cy - ys[k]) ** 2 <= reach * reach:
                    n += hist[r, c]
                    s += hist_t[r, c]
        out[k] = s / n if n > 0 else np.nan
    return out


@njit(cache=True, nogil=True)
def _union(parts, scratch):
    """The cells that occur in any array of ``parts``, each once, in the order first met (the set
    ``np.unique`` of their concatenation gives, unsorted: the detectors sort the cells they keep);
    ``scratch`` (int32, one per cell) is zero before and after."""
    total = 0
    for a in parts:
        total += a.size
    out = np.empty(total, dtype=np.int64)
    m = 0
    for a in parts:
        for c in a:
            if scratch[c] == 0:
                scratch[c] = 1
                out[m] = c
                m += 1
    out = out[:m]
    for c in out:
        scratch[c] = 0
    return out


class DetectStage:
    """Stage 2: a sparse sliding histogram over the detection window (per step only the touched
    cells are added, and subtracted when the step leaves the window), then the registered detector,
    then the LED-sized clusters, heaviest first, at most ``max_clusters``, each with the mean time of
    its events (``Cluster.t_us``: a second histogram holds the window's event times per cell).

    ``run(det) -> (clusters, over_P)``: ``over_P`` when more candidates than P were found."""

    def __init__(self, cfg, width: int, height: int, n_hist: int):
        self.cfg, self.n_hist = cfg, n_hist
        self.detector, self.needs_events = make_detector(cfg, width, height)
        w, h = -(-width // cfg.bin_px), -(-height // cfg.bin_px)
        self.hist = np.zeros((h, w), dtype=np.int32)
        self.scratch = np.zeros(h * w, dtype=np.int32)  # zero between calls (_step_cells, _union)
        self.hist_t = np.zeros((h, w))  # per cell: the sum of its window events' times - t0 (µs)
        self.t0: int | None = None  # the first event's time: the times' origin
        self.steps: deque = deque()  # (cells, counts, time sums) of each step in the window
        self.window: deque = deque()  # the window's events (detectors that read them)

    def run(self, det: np.ndarray) -> tuple[list[Cluster], bool]:
        cfg = self.cfg
        flat = self.hist.reshape(-1)
        w = self.hist.shape[1]
        flat_t = self.hist_t.reshape(-1)
        if self.t0 is None and det.size:
            self.t0 = int(det["t"][0])
        cells, counts, sums = _step_cells(det["x"], det["y"], det["t"], self.t0 or 0, cfg.bin_px, w, self.scratch)
        flat[cells] += counts.astype(np.int32)
        flat_t[cells] += sums
        self.steps.append((cells, counts, sums))
        if len(self.steps) > self.n_hist:
            old_cells, old_counts, old_sums = self.steps.popleft()
            flat[old_cells] -= old_counts.astype(np.int32)
            flat_t[old_cells] -= old_sums
        live = _union(tuple(c for c, _, _ in self.steps), self.scratch)
        if live.size == 0:
            return [], False
        win = None
        if self.needs_events:
            self.window.append(det)
            if len(self.window) > self.n_hist:
                self.window.popleft()
            win = concat_events(self.window)
        clusters = self.detector.detect(self.hist, live, win)
        over = len(clusters) > cfg.leds
        clusters = led_sized(clusters, cfg.max_cluster_radius_px)
        clusters.sort(key=lambda c: -c.weight)
        clusters = clusters[: cfg.max_clusters]
        if clusters:
            ts = _cluster_times(self.hist, self.hist_t, np.array([c.x for c in clusters]),
                                np.array([c.y for c in clusters]), np.array([c.radius for c in clusters]),
                                float(cfg.bin_px))
            t0 = self.t0
            clusters = [c if t != t else Cluster(c.x, c.y, c.weight, c.radius, t0 + t) for c, t in zip(clusters, ts.tolist())]
        return clusters, over
