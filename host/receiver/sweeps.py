"""Per-pixel evidence against propeller blades (issue 12): which events are a blade's, not a LED's.

A LED holds each level at least the scheme's shortest interval ``min(t_on, t_off)`` (SPEC.md,
Sect. 4), so on any of its pixels two polarity changes are never closer than that (less the
latency jitter; the rule uses half of it, ``sweep_us``, the same bound as the detection band-pass).
A blade crossing a pixel changes its level twice within its dwell — OFF as the dark blade enters,
ON a few hundred µs later as it leaves (ON-then-OFF for a bright blade on a dark body) — and it
comes back at the blade-pass rate. So, per pixel:

- a **sweep** is a polarity change less than ``sweep_us`` after the pixel's previous one; a polarity
  change is the first event of a run of one polarity (the run's later events are the tail of the
  same transition, however slow, so a LED's slow halo pixels do not look like sweeps);
- a **repeat** is a run of the same polarity as the pixel's last one, starting ``sweep_us`` or more
  after the pixel's last event: the level went the same way twice. A LED alone alternates; a blade
  edge whose reverse transition is too weak or slow to fire makes the same polarity on every pass
  (uav-mode2 seed 4: OFF every 4.7 ms, 5 px from LED 0, and LED 0's track took it as its second
  copy). One repeat is no evidence (a LED rising after a blade's slow dip, OFF then ON, repeats ON
  once; a noise event); a repeat of the same polarity as the pixel's previous repeat is a sweep
  (``repeats=False``, config ``sweep_repeats``: off, for comparison). Repeats are used only where
  the LED's bright level lasts ``t_on`` (dynamic and fixed N-pulse timing): the ASCII baseline holds
  it for up to 8 ``t_p``, and shot noise on a bright pixel fires stray events of either polarity in
  that time, so a LED's own edge becomes a repeat (uav-mode2-ascii seed 0, 3 s: LED 0's fall at
  1.752 s read as the second OFF repeat of its pixel and dropped; MAR 87.5 % -> 37.5 % with repeats);
- the pixel is **swept** (its events are clutter, not LED evidence) from its second sweep on — a
  blade comes back at the blade-pass rate, a noise event beside a LED's edge does not: one sweep
  alone marks nothing — until twice its last sweep-to-sweep interval has passed without another (a
  periodic blade is due again after one interval; two allow one pass to be missed). Two sweeps
  farther apart than the transmission-gap threshold are not periodic (no blade is that slow).

The mask is per pixel, not per blob: a LED one pixel from a blade keeps its own pixels, while the
blade's pixels — also those inside the LED's disc — stop making edges. State is carried across
calls (chunking does not change it).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .prefetch import prefetch

NEVER = -(2**30)  # int32 state: "no such event yet"
# times are int32 µs after ``SweepMask.base``; one older than ``FLOOR`` reads as FLOOR (rebase): far
# beyond every interval the rule compares (sweep_us, hold_max_us), so no comparison changes
FLOOR = -(2**28)
REBASE_AFTER = 2**28  # µs (~4.5 min): the base moves up when a call's events reach this far past it
# state columns per pixel (int32, 8 = 32 bytes, aligned: one cache line per event): polarity of the
# last run (-1 none), time of the last polarity change, time of the last sweep, interval between the
# last two sweeps (0: one sweep so far), time of the pixel's last event, the last repeat (2 x its
# time + its polarity); two spare
C_POL, C_CHANGE, C_SWEEP, C_PERIOD, C_LAST, C_REPEAT = range(6)
NCOL = 8
PREFETCH_AHEAD = 32  # events: the state of event i + this is prefetched while event i is read (prefetch.py)


@njit(cache=True)
def _sweep_kernel(x, y, t, p, keep, width, height, base, sweep_us, hold_max_us, repeats, flat, clutter):
    """``flat``: the state, ``NCOL`` int32 per pixel, prefetched ahead (events land on random pixels
    of a 29 MB table, as in ``filters._filter_kernel``)."""
    n = t.size
    for i in range(n):
        j = i + PREFETCH_AHEAD
        if j < n:
            xj, yj = np.int64(x[j]), np.int64(y[j])
            if xj < width and yj < height:
                prefetch(flat, (yj * width + xj) * NCOL)
        clutter[i] = False
        if not keep[i]:
            continue
        xi, yi = np.int64(x[i]), np.int64(y[i])
        if xi >= width or yi >= height:
            continue
        k = (yi * width + xi) * NCOL
        ti = np.int64(t[i] - base)
        pol = 1 if p[i] > 0 else 0
        if flat[k + C_POL] != pol:  # a polarity change: the first event of a new run
            if ti - np.int64(flat[k + C_CHANGE]) < sweep_us:  # two changes closer than a LED makes: a sweep
                last = np.int64(flat[k + C_SWEEP])
                if last > NEVER:
                    flat[k + C_PERIOD] = ti - last
                flat[k + C_SWEEP] = ti
            flat[k + C_POL] = pol
            flat[k + C_CHANGE] = ti
        elif repeats and ti - np.int64(flat[k + C_LAST]) >= sweep_us:  # a new run of the same polarity: a repeat
            prev = np.int64(flat[k + C_REPEAT])
            if prev > NEVER and (prev & 1) == pol:  # the same polarity repeats again: a sweep
                last = np.int64(flat[k + C_SWEEP])
                flat[k + C_PERIOD] = ti - (last if last > prev >> 1 else prev >> 1)
                flat[k + C_SWEEP] = ti
            flat[k + C_REPEAT] = 2 * ti + pol
            flat[k + C_CHANGE] = ti
        flat[k + C_LAST] = ti
        last = np.int64(flat[k + C_SWEEP])
        if last > NEVER:
            period = np.int64(flat[k + C_PERIOD])
            clutter[i] = 0 < period <= hold_max_us and ti - last <= 2 * period


class SweepMask:
    """Stage 1b: ``run(ev, keep) -> clutter``, the events (among ``keep``) on swept pixels.

    ``sweep_us``: half the shortest ON/OFF interval (``Resolved.highpass_min_us``); ``hold_max_us``:
    the transmission-gap threshold t_off + (G + G_T) / 2 (the longest blade-pass interval taken as
    periodic)."""

    def __init__(self, width: int, height: int, sweep_us: int, hold_max_us: int, repeats: bool = True):
        self.width, self.height = width, height
        self.sweep_us, self.hold_max_us = int(sweep_us), int(hold_max_us)
        self.state = np.zeros((width * height, NCOL), dtype=np.int32)
        self.repeats = bool(repeats)
        self.base: int | None = None  # µs: state times are relative to it
        self.state[:, C_POL] = -1
        for c in (C_CHANGE, C_SWEEP, C_LAST, C_REPEAT):
            self.state[:, c] = NEVER
        self.swept_events = 0

    def _rebase(self, t_first: int) -> None:
        """Move the base to ``t_first`` (times stay exact but for those older than FLOOR)."""
        shift = int(t_first) - self.base
        for c, unit in ((C_CHANGE, 1), (C_SWEEP, 1), (C_LAST, 1), (C_REPEAT, 2)):
            col = self.state[:, c].astype(np.int64)
            valid = col > NEVER
            moved = col - unit * shift
            if unit == 2:  # keep the polarity bit
                moved = np.where(moved < 2 * FLOOR, 2 * FLOOR + (col & 1), moved)
            else:
                moved = np.maximum(moved, FLOOR)
            self.state[:, c] = np.where(valid, moved, NEVER).astype(np.int32)
        self.base = int(t_first)

    def run(self, ev: np.ndarray, keep: np.ndarray) -> np.ndarray:
        clutter = np.zeros(ev.size, dtype=np.bool_)
        if ev.size:
            t = ev["t"]
            if self.base is None:
                self.base = int(t[0])
            if int(t[-1]) - self.base > REBASE_AFTER:
                self._rebase(int(t[0]))
            _sweep_kernel(ev["x"], ev["y"], t, ev["p"], keep, self.width, self.height, self.base, self.sweep_us,
                          self.hold_max_us, self.repeats, self.state.reshape(-1), clutter)
            self.swept_events += int(clutter.sum())
        return clutter
