"""Window events -> the network's input: a fixed number of points, normalised (pure numpy).

The paper samples a fixed number of events from the window at random and normalises them. On the
simulated UAV, after the receiver's detection filters, a 20 ms window holds ~60-90 k propeller
events and a few hundred LED events (~1 %), so a uniform sample of a few hundred events holds only a
handful of LED events. We therefore sample *pixels*, not events: the window's events are counted per
pixel and the ``n_points`` pixels with the most events are kept (ties broken by a fixed hash of the
pixel index, so the selection is deterministic). Each point is

    ((x - cx) / s, (y - cy) / s, c / c_max, log1p(c) / 4, log(s) / 5)

with (cx, cy) the count-weighted centroid of the kept pixels, s their count-weighted RMS radius
(at least ``MIN_SCALE_PX``) and c the pixel's event count. A window with fewer active pixels than
``n_points`` repeats pixels (max pooling is unaffected by repeats). The network predicts centres in
the same normalised frame; ``denormalise`` maps them back to pixels.

Known limit: the selection ranks pixels by their event count only. In mode 3 a LED sends a few
pulses per window (LED_1: one), so its pixels have 1-7 events, as many as the propellers' — they
are then not among the kept pixels and the detector does not see them (measured: detection rate 0
on ``uav-mode3``; ``compare``). Event times (LED pixels fire together, propeller events do not)
are not used yet.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

N_FEATURES = 5
MIN_SCALE_PX = 3.0


@dataclass
class PointSet:
    pts: np.ndarray  # (n_points, N_FEATURES) float32
    cx: float
    cy: float
    scale: float
    n_pixels: int  # active pixels in the window (before selection)


def pixel_counts(x: np.ndarray, y: np.ndarray, width: int, height: int) -> np.ndarray:
    """Events per pixel (flat, row-major, length width * height); events outside are ignored."""
    xi = np.asarray(x, dtype=np.int64)
    yi = np.asarray(y, dtype=np.int64)
    if xi.size and (xi.max() >= width or yi.max() >= height or xi.min() < 0 or yi.min() < 0):
        ok = (xi >= 0) & (yi >= 0) & (xi < width) & (yi < height)
        xi, yi = xi[ok], yi[ok]
    return np.bincount(yi * width + xi, minlength=width * height)


def _tiebreak(pix: np.ndarray) -> np.ndarray:
    """A fixed pseudo-random fraction in [0, 0.5) per pixel index (Knuth multiplicative hash)."""
    h = (pix.astype(np.uint64) * np.uint64(2654435761)) & np.uint64(0xFFFFFFFF)
    return h.astype(np.float64) / 2.0 ** 33


def select_pixels(counts: np.ndarray, n_points: int) -> tuple[np.ndarray, np.ndarray]:
    """(flat pixel indices, counts) of the ``n_points`` most active pixels (sorted by index)."""
    nz = np.flatnonzero(counts)
    if nz.size > n_points:
        score = counts[nz] + _tiebreak(nz)
        keep = np.argpartition(-score, n_points - 1)[:n_points]
        nz = np.sort(nz[keep])
    return nz, counts[nz]


def make_points(pix: np.ndarray, c: np.ndarray, width: int, n_points: int) -> PointSet | None:
    """The normalised point set of the selected pixels (None for an empty window)."""
    if pix.size == 0:
        return None
    ys, xs = np.divmod(pix, width)
    xs = xs.astype(np.float64)
    ys = ys.astype(np.float64)
    w = c.astype(np.float64)
    sw = w.sum()
    cx = float((w * xs).sum() / sw)
    cy = float((w * ys).sum() / sw)
    s = float(np.sqrt((w * ((xs - cx) ** 2 + (ys - cy) ** 2)).sum() / sw))
    s = max(s, MIN_SCALE_PX)
    cmax = float(w.max())
    feats = np.empty((pix.size, N_FEATURES), dtype=np.float32)
    feats[:, 0] = (xs - cx) / s
    feats[:, 1] = (ys - cy) / s
    feats[:, 2] = w / cmax
    feats[:, 3] = np.log1p(w) / 4.0
    feats[:, 4] = np.log(s) / 5.0
    if pix.size < n_points:
        feats = feats[np.arange(n_points) % pix.size]
    return PointSet(feats, cx, cy, s, int(pix.size))


def window_points(x, y, width: int, height: int, n_points: int):
    """(PointSet or None, per-pixel counts) of one window's events."""
    counts = pixel_counts(x, y, width, height)
    pix, c = select_pixels(counts, n_points)
    return make_points(pix, c, width, n_points), counts


def denormalise(ps: PointSet, xy: np.ndarray) -> np.ndarray:
    """Normalised (..., 2) centres -> pixels."""
    return np.asarray(xy, dtype=np.float64) * ps.scale + np.array([ps.cx, ps.cy])


def normalise(ps: PointSet, xy_px: np.ndarray) -> np.ndarray:
    return (np.asarray(xy_px, dtype=np.float64) - np.array([ps.cx, ps.cy])) / ps.scale


def refine(counts: np.ndarray, width: int, height: int, centres: np.ndarray, iters: int = 2,
           r_min: float = 1.5, r_max: float = 4.0) -> list[tuple[float, float, int, float]]:
    """Mean-shift each predicted centre onto the events around it: per centre (x, y, events within
    the radius, RMS radius). The radius is 0.35 x the distance to the nearest other centre, clipped
    to [r_min, r_max] px, so neighbouring LEDs do not pull each other."""
    img = counts.reshape(height, width)
    out = []
    n = len(centres)
    for i in range(n):
        cx, cy = float(centres[i][0]), float(centres[i][1])
        r = r_max
        for j in range(n):
            if j != i:
                r = min(r, 0.35 * float(np.hypot(centres[j][0] - cx, centres[j][1] - cy)))
        r = max(r, r_min)
        weight, rms = 0, 0.0
        for _ in range(iters):
            x0, x1 = max(0, int(np.floor(cx - r))), min(width - 1, int(np.ceil(cx + r)))
            y0, y1 = max(0, int(np.floor(cy - r))), min(height - 1, int(np.ceil(cy + r)))
            if x1 < x0 or y1 < y0:
                break
            patch = img[y0:y1 + 1, x0:x1 + 1].astype(np.float64)
            yy, xx = np.mgrid[y0:y1 + 1, x0:x1 + 1]
            patch = np.where((xx - cx) ** 2 + (yy - cy) ** 2 <= r * r, patch, 0.0)
            sw = patch.sum()
            if sw <= 0:
                break
            nx, ny = float((patch * xx).sum() / sw), float((patch * yy).sum() / sw)
            weight = int(sw)
            rms = float(np.sqrt(max((patch * ((xx - nx) ** 2 + (yy - ny) ** 2)).sum() / sw, 0.0)))
            cx, cy = nx, ny
        out.append((cx, cy, weight, rms))
    return out
