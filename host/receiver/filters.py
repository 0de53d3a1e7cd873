"""Event filters with per-pixel state carried across calls (Sect. II-B).

All kernels walk events in time order and keep, per pixel, the time of its last event (and of
its last event of each polarity), so results do not depend on how the stream is chunked.
- refractory: drop an event less than ``refractory_us`` after the previous event of its pixel;
- high-pass (detection only): keep an event whose pixel fired the *other* polarity within
  ``highpass_us`` — the fast ON/OFF alternation of a blinking LED, not slow lamp flicker or drift;
- neighbourhood (background activity): keep an event only if one of its 8 neighbours fired within
  ``neighbour_us``;
- hot pixels: masked by a periodic census (``HotPixelCensus``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

NEVER = np.int64(-(2**62))


class PixelState:
    """Per pixel, one row of 4 times (µs): last event, last OFF, last ON, last event kept for decoding.
    One row per pixel keeps a pixel's state in one cache line."""

    def __init__(self, width: int, height: int):
        self.width, self.height = width, height
        self.times = np.full((width * height, 4), NEVER, dtype=np.int64)


@njit(cache=True)
def _filter_kernel(x, y, t, p, width, height, refractory, highpass, neighbour, hot, times, counts,
                   keep_raw, keep_det):
    outside = 0
    for i in range(t.size):
        xi = np.int64(x[i])
        yi = np.int64(y[i])
        if xi >= width or yi >= height:
            keep_raw[i] = False
            keep_det[i] = False
            outside += 1
            continue
        k = yi * width + xi
        counts[k] += 1
        ti = t[i]
        pi = 1 if p[i] > 0 else 0
        if hot[k] or (refractory > 0 and ti - times[k, 0] < refractory):
            times[k, 0] = ti
            keep_raw[i] = False
            keep_det[i] = False
            continue
        times[k, 0] = ti
        keep_raw[i] = True
        fast = ti - times[k, 2 - pi] <= highpass  # column 1 = last OFF, 2 = last ON: the other polarity
        times[k, 1 + pi] = ti
        near = False
        if fast:
            for dy in range(-1, 2):
                yy = yi + dy
                if yy < 0 or yy >= height:
                    continue
                for dx in range(-1, 2):
                    xx = xi + dx
                    if (dx == 0 and dy == 0) or xx < 0 or xx >= width:
                        continue
                    if ti - times[yy * width + xx, 3] <= neighbour:
                        near = True
        times[k, 3] = ti
        keep_det[i] = near
    return outside


def filter_events(ev: np.ndarray, state: PixelState, cfg, hot: "HotPixelCensus") -> tuple[np.ndarray, np.ndarray, int]:
    """(keep for decoding, keep for detection, events outside the sensor); updates ``state`` and
    the census. Events outside the sensor are never kept."""
    n = ev.size
    keep_raw = np.empty(n, dtype=np.bool_)
    keep_det = np.empty(n, dtype=np.bool_)
    outside = 0
    if n:
        outside = _filter_kernel(ev["x"], ev["y"], ev["t"], ev["p"], state.width, state.height, cfg.refractory_us,
                       cfg.highpass_us, cfg.neighbour_us, hot.mask, state.times, hot.counts, keep_raw, keep_det)
    return keep_raw, keep_det, int(outside)


class HotPixelCensus:
    """Counts events per pixel over fixed periods of event time; after each period, a pixel whose
    count exceeds ``ratio`` x the largest of its 8 neighbours (and ``min_count``) is masked."""

    def __init__(self, width: int, height: int, period_us: int, ratio: float, min_count: int):
        self.width, self.height = width, height
        self.period, self.ratio, self.min_count = period_us, ratio, min_count
        self.counts = np.zeros(width * height, dtype=np.int64)
        self.mask = np.zeros(width * height, dtype=np.bool_)
        self.period_index: int | None = None
        self.masked_total = 0

    def tick(self, t_start: int) -> None:
        """Called before the events of a step that starts at ``t_start`` are counted (by the filter
        kernel); runs the census when a new period begins. Steps never straddle a period."""
        idx = t_start // self.period if self.period > 0 else 0
        if self.period_index is None:
            self.period_index = idx
        if idx != self.period_index:
            self._census()
            self.period_index = idx

    def _census(self) -> None:
        c = self.counts.reshape(self.height, self.width)
        pad = np.pad(c, 1)
        neigh = np.zeros_like(c)
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                if dx or dy:
                    neigh = np.maximum(neigh, pad[1 + dy:1 + dy + self.height, 1 + dx:1 + dx + self.width])
        hot = (c >= self.min_count) & (c > self.ratio * neigh)
        self.mask |= hot.ravel()
        self.masked_total = int(self.mask.sum())
        self.counts[:] = 0
