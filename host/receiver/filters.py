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

from .prefetch import prefetch
from .sweeps import NCOL, SweepMask, aligned_rows, sweep_event, W_BASE, W_HOLD_MAX_US, W_REPEATS, W_SPREAD_US, W_SWEEP_US

NEVER = np.int32(-(2**31) + 1)
REBASE_AFTER = 2**30  # µs (~18 min): then the stored times are shifted so int32 never overflows
# the count column's top bit: the pixel is masked hot (``PixelState.mark_hot``; the count is the low 31
# bits: a period's count never reaches 2^31). ``_filter_whole`` reads it from the row it loads anyway,
# where the bit mask ``HotPixelCensus.bits`` (115 kB) cost a load from L2 per event (~1 ns on bench-dense)
HOT_FLAG = np.int32(-(2**31))
COUNT_BITS = np.int32(2**31 - 1)


class PixelState:
    """Per pixel one row of 4 int32: last OFF, last ON, last event kept for decoding (µs, relative
    to ``base``), and the event count of the current hot-pixel period. 16 bytes per pixel keep a
    pixel's state in one cache line and the whole sensor's in ~15 MB. ``ncol`` = 8: 4 more int32
    per pixel for the sweep rule (``sweeps.SweepMask(..., rows=state.rows)``), in the same 32-byte row
    (rows start on a 64-byte boundary: a row never straddles two cache lines). The count's top bit
    (``HOT_FLAG``) marks the pixels of a hot-pixel mask (``mark_hot``) for ``_filter_whole``."""

    def __init__(self, width: int, height: int, ncol: int = 4):
        self.width, self.height = width, height
        self.rows = aligned_rows(width * height, ncol)
        self.rows[:, :3] = NEVER
        self.base: int | None = None
        self.hot_bits = None  # the mask (``HotPixelCensus.bits``) whose pixels carry HOT_FLAG now
        self.hot_marked = np.zeros(0, dtype=np.int64)  # those pixels

    def mark_hot(self, bits: np.ndarray) -> None:
        """Make the count column's ``HOT_FLAG`` say ``bits`` (the hot-pixel mask, 8 pixels a byte,
        little bit order), unless it already does (the same array object: the census makes a new
        one whenever the mask changes, and ``clear_hot`` after it zeroes the counts)."""
        if bits is self.hot_bits:
            return
        self.rows[self.hot_marked, 3] &= COUNT_BITS
        idx = np.flatnonzero(np.unpackbits(bits, count=self.width * self.height, bitorder="little"))
        self.rows[idx, 3] |= HOT_FLAG
        self.hot_bits, self.hot_marked = bits, idx

    def clear_hot(self) -> None:
        """The flags are gone (the census zeroed the count column): ``mark_hot`` sets them again."""
        self.hot_bits, self.hot_marked = None, np.zeros(0, dtype=np.int64)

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
        """The event count of each pixel in this hot-pixel period (a copy, without ``HOT_FLAG``)."""
        return self.rows[:, 3] & COUNT_BITS


# the filter kernel's parameter record (``filter_params``): int64, by these indices
F_WIDTH, F_HEIGHT, F_REFRACTORY, F_HIGHPASS, F_HIGHPASS_MIN, F_NEIGHBOUR = range(6)
NFPARAM = 6
PREFETCH_AHEAD = 32  # events: the pixel state of event i + this is prefetched while event i is filtered
if PREFETCH_AHEAD & (PREFETCH_AHEAD - 1):
    raise ImportError("filters.PREFETCH_AHEAD must be a power of 2 (_filter_whole's ring of pixels ahead)")


def filter_params(cfg, width: int, height: int) -> np.ndarray:
    """The kernel's parameter record from a config with the filter fields (µs, px)."""
    prm = np.zeros(NFPARAM, dtype=np.int64)
    prm[F_WIDTH], prm[F_HEIGHT] = width, height
    prm[F_REFRACTORY], prm[F_NEIGHBOUR] = cfg.refractory_us, cfg.neighbour_us
    prm[F_HIGHPASS], prm[F_HIGHPASS_MIN] = cfg.highpass_us, cfg.highpass_min_us
    return prm


@njit(cache=True, inline="never", nogil=True)
def _near(flat, ncol, halo_lo, halo_hi, y0, y1, xi, yi, ti, width, height, neighbour) -> bool:
    """Whether one of the 8 neighbours of (xi, yi) kept an event within ``neighbour`` of ``ti``
    (a function of its own: the main loop stays small), on the ``ncol``-column table as 1-D
    (``flat``). Pixel rows ``y0 - 1`` and ``y1`` (just outside the band the caller owns) are read
    from the band's own copies ``halo_lo``, ``halo_hi``; a pass over the whole sensor gives
    ``y0 = 0``, ``y1 = height`` and never reads them."""
    for dy in range(-1, 2):
        yy = yi + dy
        if yy < 0 or yy >= height:
            continue
        for dx in range(-1, 2):
            xx = xi + dx
            if (dx == 0 and dy == 0) or xx < 0 or xx >= width:
                continue
            if yy < y0:
                last = halo_lo[xx, 2]
            elif yy >= y1:
                last = halo_hi[xx, 2]
            else:
                last = flat[(yy * width + xx) * ncol + 2]
            if ti - last <= neighbour:
                return True
    return False


@njit(cache=True, inline="never", nogil=True)
def _off_band(ev, i, base, hot, y0, y1, halo_lo, halo_hi, width, height, refractory, keep_raw, keep_edge,
              sweep) -> int:
    """``_filter_band``'s rare events, kept out of its main loop: an event off the sensor (returns 1
    when this band answers for it: its mask entries cleared) or in one of the halo rows just outside
    the band (the band's copy of its pixel state updated by the band's own rule); else nothing (0)."""
    xi = np.int64(ev[i].x)
    yi = np.int64(ev[i].y)
    if xi >= width or yi >= height:
        if (y0 <= yi < y1) or (yi >= height and y1 == height):
            keep_raw[i] = False
            if sweep:
                keep_edge[i] = False
            return 1
        return 0
    if yi == y0 - 1 or yi == y1:  # a halo row: keep the band's copy of its pixel state
        ti = np.int32(ev[i].t - base)
        pi = 1 if ev[i].p > 0 else 0
        k = yi * width + xi
        h = halo_lo if yi == y0 - 1 else halo_hi
        last = max(h[xi, 0], h[xi, 1])
        h[xi, pi] = ti
        if not ((hot[k >> 3] >> (k & 7)) & 1 or (refractory > 0 and ti - last < refractory)):
            h[xi, 2] = ti
    return 0


@njit(cache=True, nogil=True)
def _filter_band(ev, base, prm, hot, rows, flat, y0, y1, halo_lo, halo_hi, keep_raw, det_idx, wprm, keep_edge):
    """Filter the events (``ev``: records with fields x, y, t, p, e.g. ``EVENT_DTYPE``) of pixel
    rows ``y0 <= y < y1`` (one band of the sensor; the whole sensor when ``y0 == 0`` and ``y1 ==
    height``) in stream order; returns (the count of events outside the sensor that this band
    answers for: x off the sensor in its rows, y off the sensor when it is the last band; how many
    of its events are kept for detection). Writes ``keep_raw`` (and ``keep_edge``) of its own events
    only, and the indices of its events kept for detection, in stream order, to ``det_idx[:m]``.

    The events of the pixel rows just outside the band (``y0 - 1``, ``y1``) update the band's
    copies of those rows (``halo_lo``, ``halo_hi``: copies of ``rows`` at the start of the call)
    by the same per-pixel rule as their own band does, so the neighbour test reads exactly what
    it would in one pass over the whole sensor: bands can run at once, on threads (nogil), and
    give the same result. ``flat``: ``rows`` as 1-D (for the prefetch); ``hot``: the hot-pixel
    mask as bits (``HotPixelCensus.bits``: 115 kB for 1280 x 720, it stays in the cache).
    Off-sensor and halo events go to ``_off_band`` (the main loop stays small: its values fit
    the registers); the events are read as records (one base pointer, fixed field offsets).

    ``wprm`` (``sweeps.SweepMask.prepare``; empty: no sweep rule): each event kept for decoding
    also goes through the sweep rule on its pixel's row (``sweeps.sweep_event``: ``rows`` then has
    ``sweeps.NCOL`` columns), and ``keep_edge`` is ``keep_raw`` less the events on swept pixels.
    numba's on-disk cache of this kernel is keyed on this file only, not on ``sweeps.py`` whose rule
    is compiled into it: a change of ``sweep_event`` needs this file changed too (or the cache
    cleared), else the old rule runs (as it did after issue 14's change of the repeat rule). numba
    0.68 keys the cache on a hash of this file's text, not its time: ``touch`` is not enough, the
    text must change (last: issue 14's dark lab, a change ends a sweep of repeats farther apart than
    ``spread_us``)."""
    width, height = prm[F_WIDTH], prm[F_HEIGHT]
    ncol = rows.shape[1]
    sweep = wprm.size > 0
    sbase = wprm[W_BASE] if sweep else 0
    sweep_us = wprm[W_SWEEP_US] if sweep else 0
    hold_max_us = wprm[W_HOLD_MAX_US] if sweep else 0
    repeats = sweep and wprm[W_REPEATS] != 0
    spread_us = wprm[W_SPREAD_US] if sweep else 0
    refractory, neighbour = prm[F_REFRACTORY], prm[F_NEIGHBOUR]
    highpass, highpass_min = prm[F_HIGHPASS], prm[F_HIGHPASS_MIN]
    lo, hi = y0 - 1, y1  # the halo rows (may lie outside the sensor: then no event has them)
    outside = 0
    m = 0
    n = ev.size
    for i in range(n):
        j = i + PREFETCH_AHEAD
        if j < n:
            xj = np.int64(ev[j].x)
            yj = np.int64(ev[j].y)
            if xj < width and lo <= yj <= hi and yj < height:
                prefetch(flat, (yj * width + xj) * ncol)
        xi = np.int64(ev[i].x)
        yi = np.int64(ev[i].y)
        if xi >= width or yi <= lo or yi >= hi:  # off the sensor (hi <= height), a halo row or another band's
            if lo <= yi <= hi or yi >= height:  # ... of which only these can concern this band
                outside += _off_band(ev, i, base, hot, y0, y1, halo_lo, halo_hi, width, height, refractory,
                                     keep_raw, keep_edge, sweep)
            continue
        tt = ev[i].t
        ti = np.int32(tt - base)
        pi = 1 if ev[i].p > 0 else 0
        k = yi * width + xi
        rows[k, 3] += 1
        last = max(rows[k, 0], rows[k, 1])
        if (hot[k >> 3] >> (k & 7)) & 1 or (refractory > 0 and ti - last < refractory):
            rows[k, pi] = ti
            keep_raw[i] = False
            if sweep:
                keep_edge[i] = False
            continue
        keep_raw[i] = True
        if sweep:  # before the pixel's last kept event becomes this one
            keep_edge[i] = not sweep_event(flat, k * NCOL, np.int64(tt - sbase), pi, np.int64(ti) - rows[k, 2], sweep_us,
                                           hold_max_us, repeats, spread_us)
        since = ti - rows[k, 1 - pi]
        fast = highpass_min <= since <= highpass  # the other polarity fired at a pulse's timing
        rows[k, pi] = ti
        if fast and _near(flat, ncol, halo_lo, halo_hi, y0, y1, xi, yi, ti, width, height, neighbour):
            det_idx[m] = i
            m += 1
        rows[k, 2] = ti
    return outside, m


@njit(cache=True, nogil=True)
def _filter_whole(ev, base, prm, flat, keep_raw, det_idx, wprm, keep_edge):
    """``_filter_band`` over the whole sensor in one band (``y0 = 0``, ``y1 = height``: no halo
    rows) with the sweep rule, on the ``NCOL``-column table as 1-D (``flat``): the same rule, event
    by event, and the same results (tests/test_receiver_filter_whole.py), with the column offsets,
    the row length and the sweep flag constants of the code rather than values read per event
    (the loop's work is mostly instructions, not cache misses: with the table in L1 the general
    kernel still costs ~20 ns per event). What ``filter_step`` runs for one band with a sweep rule.
    The hot pixels are those whose count carries ``HOT_FLAG`` (``PixelState.mark_hot``: the count,
    incremented first, is then negative), read from the row the event loads anyway; the band-pass
    ``highpass_min <= since <= highpass`` is one unsigned comparison; each event's pixel is found
    once, when its row is prefetched (a ring of the next ``PREFETCH_AHEAD``). Returns (events outside
    the sensor, events kept for detection)."""
    width, height = prm[F_WIDTH], prm[F_HEIGHT]
    sbase = wprm[W_BASE]
    sweep_us = wprm[W_SWEEP_US]
    hold_max_us = wprm[W_HOLD_MAX_US]
    repeats = wprm[W_REPEATS] != 0
    spread_us = wprm[W_SPREAD_US]
    refractory, neighbour = prm[F_REFRACTORY], prm[F_NEIGHBOUR]
    no_halo = np.empty((0, NCOL), flat.dtype)  # the whole sensor: _near reads no halo row
    hp_lo = prm[F_HIGHPASS_MIN]  # since - hp_lo, as unsigned, <= hp_span: hp_lo <= since <= highpass
    span = prm[F_HIGHPASS] - hp_lo
    if span < 0:  # an empty band: no since passes (since - 2^62 is negative: huge as unsigned)
        hp_lo, span = np.int64(2**62), 0
    hp_span = np.uint64(span)
    outside = 0
    m = 0
    n = ev.size
    # the pixel of each of the next PREFETCH_AHEAD events (-1: off the sensor), found when its row is
    # prefetched and read back when its turn comes: each event's x, y are read and checked once
    ahead = np.empty(PREFETCH_AHEAD, dtype=np.int64)
    for j in range(min(n, PREFETCH_AHEAD)):
        xj = np.int64(ev[j].x)
        yj = np.int64(ev[j].y)
        ahead[j] = yj * width + xj if xj < width and yj < height else -1
    for i in range(n):
        slot = i & (PREFETCH_AHEAD - 1)
        k = ahead[slot]
        j = i + PREFETCH_AHEAD
        if j < n:
            xj = np.int64(ev[j].x)
            yj = np.int64(ev[j].y)
            kj = -1
            if xj < width and yj < height:
                kj = yj * width + xj
                prefetch(flat, kj * NCOL)
            ahead[slot] = kj
        if k < 0:  # off the sensor: never kept, no state
            keep_raw[i] = False
            keep_edge[i] = False
            outside += 1
            continue
        tt = ev[i].t
        ti = np.int32(tt - base)
        pi = 1 if ev[i].p > 0 else 0
        r = k * NCOL
        count = flat[r + 3] + 1
        flat[r + 3] = count
        if count < 0 or (refractory > 0 and ti - max(flat[r], flat[r + 1]) < refractory):  # hot, refractory
            flat[r + pi] = ti
            keep_raw[i] = False
            keep_edge[i] = False
            continue
        keep_raw[i] = True
        # before the pixel's last kept event becomes this one
        keep_edge[i] = not sweep_event(flat, r, np.int64(tt - sbase), pi, np.int64(ti) - flat[r + 2], sweep_us,
                                       hold_max_us, repeats, spread_us)
        since = np.int64(ti) - flat[r + 1 - pi]
        fast = np.uint64(since - hp_lo) <= hp_span  # the other polarity fired at a pulse's timing
        flat[r + pi] = ti
        if fast and _near(flat, NCOL, no_halo, no_halo, 0, height, np.int64(ev[i].x), np.int64(ev[i].y), ti, width, height,
                                 neighbour):
            det_idx[m] = i
            m += 1
        flat[r + 2] = ti
    return outside, m


_NO_HALO = np.zeros((1, 4), dtype=np.int32)
_NO_SWEEP = np.zeros(0, dtype=np.int64)


def band_edges(y: np.ndarray, height: int, bands: int) -> list[int]:
    """Pixel-row bounds of ``bands`` bands with about as many of these events each (a cut never
    splits a row; each band at least one row; bounds change nothing but the balance)."""
    bands = max(1, min(bands, height))
    if bands == 1:
        return [0, height]
    counts = np.bincount(np.minimum(y, height - 1).astype(np.int64), minlength=height)
    cum = np.cumsum(counts)
    cuts = np.searchsorted(cum, cum[-1] * np.arange(1, bands) / bands, side="left") + 1
    edges = [0]
    for c in cuts.tolist():
        edges.append(min(max(int(c), edges[-1] + 1), height - (bands - len(edges))))
    edges.append(height)
    return edges


def filter_events(ev: np.ndarray, state: PixelState, cfg, hot: "HotPixelCensus", pool=None, bands: int = 1,
                  prm: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, int]:
    """(keep for decoding, keep for detection, events outside the sensor); updates ``state`` and
    the census counts. Events outside the sensor are never kept.

    ``bands`` > 1 with ``pool`` (a ``concurrent.futures`` executor): the sensor is cut into that
    many bands of pixel rows, filtered at once (``_filter_band``); the result is the same."""
    keep_raw, keep_det, _, outside = filter_and_sweep(ev, state, cfg, hot, pool, bands, prm)
    return keep_raw, keep_det, outside


def filter_and_sweep(ev: np.ndarray, state: PixelState, cfg, hot: "HotPixelCensus", pool=None, bands: int = 1,
                     prm: np.ndarray | None = None, sweep=None) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """``filter_events`` and, with ``sweep`` (a ``sweeps.SweepMask`` on ``state.rows``), the sweep
    rule in the same pass: (keep for decoding, keep for detection, keep for edges: those kept for
    decoding less the events on swept pixels (without ``sweep``: keep for decoding), outside)."""
    keep_raw, det_idx, keep_edge, outside = filter_step(ev, state, cfg, hot, pool, bands, prm, sweep)
    keep_det = np.zeros(ev.size, dtype=np.bool_)
    keep_det[det_idx] = True
    return keep_raw, keep_det, keep_edge, outside


def filter_step(ev: np.ndarray, state: PixelState, cfg, hot: "HotPixelCensus", pool=None, bands: int = 1,
                prm: np.ndarray | None = None, sweep=None) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """``filter_and_sweep`` with the events kept for detection as their indices (int64, in stream
    order) instead of a mask: what ``FilterStage`` uses (the kernel writes the indices as it keeps
    them, so no later pass over a mask of every event picks them out)."""
    n = ev.size
    keep_raw = np.empty(n, dtype=np.bool_)
    keep_edge = np.empty(n, dtype=np.bool_) if sweep is not None else keep_raw
    outside = 0
    if not n:
        return keep_raw, np.zeros(0, dtype=np.int64), keep_edge, 0
    if prm is None:
        prm = filter_params(cfg, state.width, state.height)
    t = ev["t"]
    state.rebase(int(t[0]))
    wprm = sweep.prepare(int(t[0]), int(t[-1])) if sweep is not None else _NO_SWEEP
    rows, W, H = state.rows, state.width, state.height
    flat = rows.reshape(-1)
    if (bands <= 1 or pool is None) and wprm.size and rows.shape[1] == NCOL:
        det_idx = np.empty(n, dtype=np.int64)
        state.mark_hot(hot.bits)
        outside, m = _filter_whole(ev, state.base, prm, flat, keep_raw, det_idx, wprm, keep_edge)
        det_idx = det_idx[:m]
    elif bands <= 1 or pool is None:
        det_idx = np.empty(n, dtype=np.int64)
        outside, m = _filter_band(ev, state.base, prm, hot.bits, rows, flat, 0, H, _NO_HALO, _NO_HALO, keep_raw,
                                  det_idx, wprm, keep_edge)
        det_idx = det_idx[:m]
    else:
        edges = band_edges(ev["y"], H, bands)
        jobs = []
        for y0, y1 in zip(edges[:-1], edges[1:]):
            lo = rows[(y0 - 1) * W:y0 * W].copy() if y0 > 0 else _NO_HALO
            hi = rows[y1 * W:(y1 + 1) * W].copy() if y1 < H else _NO_HALO
            jobs.append((ev, state.base, prm, hot.bits, rows, flat, y0, y1, lo, hi, keep_raw,
                         np.empty(n, dtype=np.int64), wprm, keep_edge))
        futures = [pool.submit(_filter_band, *job) for job in jobs[1:]]
        results = [_filter_band(*jobs[0])] + [f.result() for f in futures]
        outside = sum(o for o, _ in results)
        det_idx = np.sort(np.concatenate([job[11][:m] for job, (_, m) in zip(jobs, results)]))
    if sweep is not None:
        sweep.swept_events += int(np.count_nonzero(keep_raw)) - int(np.count_nonzero(keep_edge))
    return keep_raw, det_idx, keep_edge, int(outside)


class HotPixelCensus:
    """After each period of event time, a pixel whose count (kept by the filter kernel in
    ``PixelState``) exceeds ``ratio`` x the largest of its 8 neighbours, and ``min_count``, is masked."""

    def __init__(self, state: PixelState, period_us: int, ratio: float, min_count: int):
        self.state = state
        self.width, self.height = state.width, state.height
        self.period, self.ratio, self.min_count = period_us, ratio, min_count
        self.mask = np.zeros(self.width * self.height, dtype=np.bool_)
        self.bits = np.packbits(self.mask, bitorder="little")  # the mask, 8 pixels a byte (the kernel reads it)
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
        _census_kernel(self.state.rows, self.width, self.height, float(self.ratio), self.min_count, self.mask)
        self.state.clear_hot()  # the kernel zeroed the count column, HOT_FLAG with it
        self.bits = np.packbits(self.mask, bitorder="little")
        self.masked_total = int(np.count_nonzero(self.mask))


@njit(cache=True, nogil=True)
def _census_kernel(rows, width, height, ratio, min_count, mask):
    """Mask each pixel whose count (``rows[:, 3]``) is at least ``min_count`` and more than
    ``ratio`` x the largest count of its 8 neighbours (none beyond the sensor's edge); then zero
    the counts (each row once no later row reads it), ``HOT_FLAG`` with them. One pass, in place of
    a dozen whole-sensor array operations. A count is the column's low 31 bits (``COUNT_BITS``)."""
    for yi in range(height):
        for xi in range(width):
            c = rows[yi * width + xi, 3] & COUNT_BITS
            if c < min_count:
                continue
            neigh = 0
            for dy in range(-1, 2):
                yy = yi + dy
                if yy < 0 or yy >= height:
                    continue
                for dx in range(-1, 2):
                    xx = xi + dx
                    if (dx == 0 and dy == 0) or xx < 0 or xx >= width:
                        continue
                    neigh = max(neigh, rows[yy * width + xx, 3] & COUNT_BITS)
            if c > ratio * neigh:
                mask[yi * width + xi] = True
        if yi >= 1:  # row yi - 1 is read by no later row: its counts are zeroed while still in the cache
            for xi in range(width):
                rows[(yi - 1) * width + xi, 3] = 0
    for xi in range(width):
        rows[(height - 1) * width + xi, 3] = 0


@njit(cache=True, nogil=True)
def _take_rows(src, idx, out):
    """Copy the rows ``idx[m]`` of ``src`` (uint8, one row per record) to row ``m`` of ``out``."""
    for m in range(idx.size):
        i = idx[m]
        for b in range(src.shape[1]):
            out[m, b] = src[i, b]


def take(ev: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """``ev[idx]`` (a new array; ``idx``: int64 indices) by a numba loop over the records' bytes
    (numpy's fancy index copies an unaligned record with a generic per-item function: uav-mode2's
    detection events cost ~7 ns per event of the step that way)."""
    if ev.ndim != 1 or not ev.flags.c_contiguous or idx.size == 0:
        return ev[idx]
    out = np.empty(idx.size, dtype=ev.dtype)
    size = ev.dtype.itemsize
    _take_rows(ev.view(np.uint8).reshape(ev.size, size), idx, out.view(np.uint8).reshape(out.size, size))
    return out


class FilterStage:
    """Stage 1 of the pipeline: per step, the hot-pixel census, the filters, and the optional
    random downsampling (by ``beta``, seeded by (seed, step index)) of what detection sees.

    ``run(ev, k, t_start) -> (keep_raw, det, outside, keep_edges)``: the mask of events kept for
    decoding, the events for detection, the count of events outside the sensor, and the mask of
    events for the edges: those kept for decoding less the events on swept pixels when ``sweep``
    (``(sweep_us, hold_max_us, repeats, spread_us)``, ``sweeps.SweepMask``) is given (its rule runs in the
    filter's pass, on the filter's pixel rows: ``self.sweep``), else the mask kept for decoding."""

    BAND_MIN_EVENTS = 4096  # a step with fewer events is filtered in one band (threads cost more than they save)

    def __init__(self, cfg, width: int, height: int, workers: int = 1, pool=None, sweep: tuple | None = None):
        self.cfg = cfg  # a FilterConfig with the high-pass bounds resolved
        self.pixels = PixelState(width, height, NCOL if sweep is not None else 4)
        self.sweep = (SweepMask(width, height, *sweep[:3], rows=self.pixels.rows, spread_us=sweep[3])
                      if sweep is not None else None)
        self.hot = HotPixelCensus(self.pixels, cfg.hot_pixel_period_us, cfg.hot_pixel_ratio, cfg.hot_pixel_min)
        self.prm = filter_params(cfg, width, height)
        self.workers, self.pool = workers, pool  # bands of the sensor filtered at once (same result)

    def run(self, ev: np.ndarray, k: int, t_start: int):
        self.hot.tick(t_start)
        bands = self.workers if ev.size >= self.BAND_MIN_EVENTS else 1
        keep_raw, det_idx, keep_edge, outside = filter_step(ev, self.pixels, self.cfg, self.hot, self.pool, bands,
                                                            self.prm, self.sweep)
        det = take(ev, det_idx)
        cfg = self.cfg
        if cfg.beta > 1.0 and det.size:
            rng = np.random.default_rng([cfg.seed, k])
            det = det[rng.random(det.size) < 1.0 / cfg.beta]
        return keep_raw, det, outside, keep_edge
