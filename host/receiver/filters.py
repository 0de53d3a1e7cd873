"""Event filters with per-pixel state carried across calls (Sect. II-B).

The kernel walks events in time order and keeps, per pixel, the time of its last event of each
polarity, so results do not depend on how the stream is chunked.
- refractory: drop an event less than ``refractory_us`` after the previous event of its pixel;
- high-pass (detection only): keep an event whose pixel fired the *other* polarity between
  ``highpass_min_us`` and ``highpass_us`` before — the ON/OFF alternation of a blinking LED at its
  pulse timing, not slow lamp flicker or drift, nor a propeller blade's quick dip (OFF as it
  enters a pixel, ON a few hundred µs later as it leaves);
- neighbourhood (background activity): keep an event only if one of its 8 neighbours fired within
  ``neighbour_us``;
- hot pixels: masked by a periodic census (``HotPixelCensus``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

NEVER = np.int32(-(2**31) + 1)
REBASE_AFTER = 2**30  # µs (~18 min): then the stored times are shifted so int32 never overflows


class PixelState:
    """Per pixel one row of 4 int32: last OFF, last ON, last event kept for decoding (µs, relative
    to ``base``), and the event count of the current hot-pixel period. 16 bytes per pixel keep a
    pixel's state in one cache line and the whole sensor's in ~15 MB."""

    def __init__(self, width: int, height: int):
        self.width, self.height = width, height
        self.rows = np.zeros((width * height, 4), dtype=np.int32)
        self.rows[:, :3] = NEVER
        self.base: int | None = None

    def rebase(self, t_first: int) -> None:
        """Keep event times minus ``base`` within int32 (called before each batch of events)."""
        if self.base is None:
            self.base = int(t_first)
        shift = int(t_first) - self.base
        if shift > REBASE_AFTER:
            times = self.rows[:, :3].astype(np.int64) - shift
            self.rows[:, :3] = np.maximum(times, NEVER).astype(np.int32)
            self.base += shift

    @property
    def counts(self) -> np.ndarray:
        return self.rows[:, 3]


@njit(cache=True, inline="never")
def _near(rows, xi, yi, ti, width, height, neighbour) -> bool:
    """Whether one of the 8 neighbours of (xi, yi) kept an event within ``neighbour`` of ``ti``
    (a function of its own: the main loop stays small)."""
    for dy in range(-1, 2):
        yy = yi + dy
        if yy < 0 or yy >= height:
            continue
        for dx in range(-1, 2):
            xx = xi + dx
            if (dx == 0 and dy == 0) or xx < 0 or xx >= width:
                continue
            if ti - rows[yy * width + xx, 2] <= neighbour:
                return True
    return False


@njit(cache=True)
def _filter_kernel(x, y, t, p, base, width, height, refractory, highpass, highpass_min, neighbour, hot, rows,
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
        rows[k, 3] += 1
        ti = np.int32(t[i] - base)
        pi = 1 if p[i] > 0 else 0
        last = max(rows[k, 0], rows[k, 1])
        if hot[k] or (refractory > 0 and ti - last < refractory):
            rows[k, pi] = ti
            keep_raw[i] = False
            keep_det[i] = False
            continue
        keep_raw[i] = True
        since = ti - rows[k, 1 - pi]
        fast = highpass_min <= since <= highpass  # the other polarity fired at a pulse's timing
        rows[k, pi] = ti
        near = False
        if fast:
            near = _near(rows, xi, yi, ti, width, height, neighbour)
        rows[k, 2] = ti
        keep_det[i] = near
    return outside


def filter_events(ev: np.ndarray, state: PixelState, cfg, hot: "HotPixelCensus") -> tuple[np.ndarray, np.ndarray, int]:
    """(keep for decoding, keep for detection, events outside the sensor); updates ``state`` and
    the census counts. Events outside the sensor are never kept."""
    n = ev.size
    keep_raw = np.empty(n, dtype=np.bool_)
    keep_det = np.empty(n, dtype=np.bool_)
    outside = 0
    if n:
        state.rebase(int(ev["t"][0]))
        outside = _filter_kernel(ev["x"], ev["y"], ev["t"], ev["p"], state.base, state.width, state.height,
                                 cfg.refractory_us, cfg.highpass_us, cfg.highpass_min_us, cfg.neighbour_us,
                                 hot.mask, state.rows,
                                 keep_raw, keep_det)
    return keep_raw, keep_det, int(outside)


class HotPixelCensus:
    """After each period of event time, a pixel whose count (kept by the filter kernel in
    ``PixelState``) exceeds ``ratio`` x the largest of its 8 neighbours, and ``min_count``, is masked."""

    def __init__(self, state: PixelState, period_us: int, ratio: float, min_count: int):
        self.state = state
        self.width, self.height = state.width, state.height
        self.period, self.ratio, self.min_count = period_us, ratio, min_count
        self.mask = np.zeros(self.width * self.height, dtype=np.bool_)
        self.period_index: int | None = None
        self.masked_total = 0

    def tick(self, t_start: int) -> None:
        """Called before the events of a step that starts at ``t_start`` are counted; runs the
        census when a new period begins. Steps never straddle a period."""
        idx = t_start // self.period if self.period > 0 else 0
        if self.period_index is None:
            self.period_index = idx
        if idx != self.period_index:
            self._census()
            self.period_index = idx

    def _census(self) -> None:
        c = self.state.counts.reshape(self.height, self.width)
        pad = np.pad(c, 1)
        neigh = np.zeros_like(c)
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                if dx or dy:
                    neigh = np.maximum(neigh, pad[1 + dy:1 + dy + self.height, 1 + dx:1 + dx + self.width])
        hot = (c >= self.min_count) & (c > self.ratio * neigh)
        self.mask |= hot.ravel()
        self.masked_total = int(self.mask.sum())
        self.state.rows[:, 3] = 0


class FilterStage:
    """Stage 1 of the pipeline: per step, the hot-pixel census, the filters, and the optional
    random downsampling (by ``beta``, seeded by (seed, step index)) of what detection sees.

    ``run(ev, k, t_start) -> (keep_raw, det, outside)``: the mask of events kept for decoding,
    the events for detection, and the count of events outside the sensor."""

    def __init__(self, cfg, width: int, height: int):
        self.cfg = cfg  # a FilterConfig with the high-pass bounds resolved
        self.pixels = PixelState(width, height)
        self.hot = HotPixelCensus(self.pixels, cfg.hot_pixel_period_us, cfg.hot_pixel_ratio, cfg.hot_pixel_min)

    def run(self, ev: np.ndarray, k: int, t_start: int):
        self.hot.tick(t_start)
        keep_raw, keep_det, outside = filter_events(ev, self.pixels, self.cfg, self.hot)
        det = ev[keep_det]
        cfg = self.cfg
        if cfg.beta > 1.0 and det.size:
            rng = np.random.default_rng([cfg.seed, k])
            det = det[rng.random(det.size) < 1.0 / cfg.beta]
        return keep_raw, det, outside
