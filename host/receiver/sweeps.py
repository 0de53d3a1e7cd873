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
  once; a noise event); a repeat of the same polarity as the pixel's previous repeat, with no
  polarity change between them, is a sweep (``repeats=False``, config ``sweep_repeats``: off, for
  comparison). A polarity change forgets the last repeat: the pixel alternated, as a LED does, so
  the level did not go the same way "again" (the OFF tail after a LED's symbol, its late events
  spread by the sensor's latency, can hold a pause longer than ``sweep_us`` at a short t_p: a
  repeat at each symbol's end; paired across the symbols between them, they swept the LED's own
  brightest pixels for 2 x ~1.1 ms, and its falls were lost: UAV 20 m, t_p 100 µs). Repeats are used only where
  the LED's bright level lasts ``t_on`` (dynamic and fixed N-pulse timing): the ASCII baseline holds
  it for up to 8 ``t_p``, and shot noise on a bright pixel fires stray events of either polarity in
  that time, so a LED's own edge becomes a repeat (uav-mode2-ascii seed 0, 3 s: LED 0's fall at
  1.752 s read as the second OFF repeat of its pixel and dropped; MAR 87.5 % -> 37.5 % with repeats);
- a polarity change **ends a sweep of repeats farther apart than the sensor's latency spread**
  (``spread_us``, config ``sweep_spread_us``: 300 µs, the simulator's latency jitter cap): two
  runs of one polarity that far apart are two level changes the same way, and a change now is
  the other way: the pixel alternated, as a LED does, the evidence is gone (a blade edge whose
  reverse never fires makes no change: its pixel stays swept). Repeats closer than that may be
  one transition's events split by their jitter — a blade's pass at t_p 100 µs, ``sweep_us``
  25 µs, splits its OFF into repeats 50-150 µs apart before the ON as it leaves (UAV 20 m, seed
  6004: that ON kept swept is what keeps 2 of 16 messages) — so they keep their mark across the
  change. The case: a LED's own pixel in the dark (indoor-dark, t_p 500 µs, ``sweep_us`` 125 µs):
  after a symbol's last fall the level decays slowly (the photoreceptor's hyperbolic decay in
  the dark, the late events' jitter at low light), the OFF tail runs through the whole gap B
  with pauses of 0.2-0.9 ms, each a repeat, two a sweep with a period of ~0.5-0.9 ms whose mark
  (twice the period) reached into the next symbol's first pulse: lost on the LED's brightest
  pixels, the symbol read one pulse short (seed 2000 at 3.2 s; MAR 80 % on seeds 2000-2004).
  No bound on the pause alone fixes that (the dark decay's pauses grow until the next rise);
  the LED's rise, a change, does;
- the pixel is **swept** (its events are clutter, not LED evidence) from its second sweep on — a
  blade comes back at the blade-pass rate, a noise event beside a LED's edge does not: one sweep
  alone marks nothing — until twice its last sweep-to-sweep interval has passed without another (a
  periodic blade is due again after one interval; two allow one pass to be missed). Two sweeps
  farther apart than the transmission-gap threshold are not periodic (no blade is that slow).

The mask is per pixel, not per blob: a LED one pixel from a blade keeps its own pixels, while the
blade's pixels — also those inside the LED's disc — stop making edges. State is carried across
calls (chunking does not change it).

Where the state lives: in the receiver, the rule runs inside the filter kernel
(``filters.filter_events(..., sweep=mask)``) on the same per-pixel row as the filter's state
(``filters.PixelState`` with ``NCOL`` columns: the filter's 4, then this rule's 4), so each event
reads one 32-byte row, one cache miss, where two tables cost two (bench-dense: the rule's own pass
over a 29 MB table was half the receiver's time). The time of the pixel's last kept event is the
filter's (column 2, in the filter's time base: the rule needs only its distance to the event).
``SweepMask.run`` applies the same rule (``sweep_event``) on a table of its own, for tests and
comparisons.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .config import ReceiverConfig
from .prefetch import prefetch

NEVER = -(2**30)  # int32 state: "no such event yet"
# times are int32 µs after ``SweepMask.base``; one older than ``FLOOR`` reads as FLOOR (rebase): far
# beyond every interval the rule compares (sweep_us, hold_max_us), so no comparison changes
FLOOR = -(2**28)
REBASE_AFTER = 2**28  # µs (~4.5 min): the base moves up when a call's events reach this far past it
# the rule's columns of a pixel's int32 row, after filters.PixelState's 4 (8 = 32 bytes, aligned: one
# cache line per event): the last polarity change (2 x its time + the polarity of the run it began;
# NEVER: no run yet), the time of the last sweep, the interval between the last two sweeps (0: one
# sweep so far; negative: the last sweep was a repeat's, which the pixel's next change may end), the last
# repeat (2 x its time + its polarity). Column ``C_LAST`` (the filter's "last event kept for decoding")
# is the time of the pixel's last kept event.
C_LAST = 2
C_CHANGE, C_SWEEP, C_PERIOD, C_REPEAT = range(4, 8)
NCOL = 8
PREFETCH_AHEAD = 32  # events: the state of event i + this is prefetched while event i is read (prefetch.py)
# the rule's parameter record (``SweepMask.params``): int64, by these indices
W_BASE, W_SWEEP_US, W_HOLD_MAX_US, W_REPEATS, W_SPREAD_US = range(5)
NWPARAM = 5
SPREAD_US = ReceiverConfig.sweep_spread_us  # µs: the sensor's latency jitter bound (the config's default)


@njit(cache=True, nogil=True, inline="always")
def sweep_event(flat, r, ti, pol, since_last, sweep_us, hold_max_us, repeats, spread_us) -> bool:
    """The rule for one kept event on the pixel row that starts at ``flat[r]`` (``flat``: the
    table as 1-D, ``r``: the pixel's index times ``NCOL``; columns ``C_CHANGE`` .. ``C_REPEAT``, at
    constant offsets from ``r``) at ``ti`` (µs after the rule's base) of polarity ``pol`` (0/1),
    ``since_last`` µs after the pixel's previous kept event; updates the row and returns whether
    the event is on a swept pixel (clutter). The caller then sets the pixel's last kept event to
    this one."""
    c2 = np.int64(flat[r + C_CHANGE])
    if c2 == NEVER or (c2 & 1) != pol:  # a polarity change: the first event of a new run
        if flat[r + C_PERIOD] < -spread_us:  # swept on repeats farther apart than one transition spreads:
            # two level changes the same way, and now the other way: it alternated, the evidence is gone
            flat[r + C_SWEEP] = NEVER
            flat[r + C_PERIOD] = 0
        if c2 != NEVER and ti - (c2 >> 1) < sweep_us:  # two changes closer than a LED makes: a sweep
            last = np.int64(flat[r + C_SWEEP])
            if last > NEVER:
                flat[r + C_PERIOD] = ti - last
            flat[r + C_SWEEP] = ti
        flat[r + C_CHANGE] = 2 * ti + pol
        flat[r + C_REPEAT] = NEVER  # the pixel alternated, as a LED does: an earlier repeat is no longer "again"
    elif repeats and since_last >= sweep_us:  # a new run of the same polarity: a repeat
        prev = np.int64(flat[r + C_REPEAT])
        if prev > NEVER and (prev & 1) == pol:  # the same polarity repeats again: a sweep
            last = np.int64(flat[r + C_SWEEP])
            flat[r + C_PERIOD] = -(ti - (last if last > prev >> 1 else prev >> 1))  # < 0: a repeat's sweep
            flat[r + C_SWEEP] = ti
        flat[r + C_REPEAT] = 2 * ti + pol
        flat[r + C_CHANGE] = 2 * ti + pol
    last = np.int64(flat[r + C_SWEEP])
    if last > NEVER:
        period = abs(np.int64(flat[r + C_PERIOD]))
        return 0 < period <= hold_max_us and ti - last <= 2 * period
    return False


@njit(cache=True, nogil=True)
def _sweep_kernel(x, y, t, p, keep, width, height, wprm, rows, flat, clutter):
    """``SweepMask.run`` on its own table (``rows``; ``flat``: it as 1-D, prefetched ahead: events
    land on random pixels of a 29 MB table, as in ``filters._filter_band``); ``C_LAST`` holds the
    last kept event's time in the rule's base."""
    base, sweep_us, hold_max_us, repeats = wprm[W_BASE], wprm[W_SWEEP_US], wprm[W_HOLD_MAX_US], wprm[W_REPEATS] != 0
    spread_us = wprm[W_SPREAD_US]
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
        k = yi * width + xi
        ti = np.int64(t[i] - base)
        clutter[i] = sweep_event(flat, k * NCOL, ti, 1 if p[i] > 0 else 0, ti - np.int64(rows[k, C_LAST]), sweep_us,
                                 hold_max_us, repeats, spread_us)
        rows[k, C_LAST] = ti


def aligned_rows(n: int, ncol: int, align: int = 64) -> np.ndarray:
    """A zeroed (n, ncol) int32 table whose first row starts on an ``align``-byte boundary (so no
    row of 16 or 32 bytes straddles two cache lines)."""
    raw = np.zeros(n * ncol * 4 + align, dtype=np.uint8)
    off = (-raw.ctypes.data) % align
    return raw[off:off + n * ncol * 4].view(np.int32).reshape(n, ncol)


def init_columns(rows: np.ndarray, own_last: bool) -> None:
    """The rule's columns of a fresh table: no run, sweep or repeat yet (and ``C_LAST``, for a
    table of the rule's own)."""
    for c in (C_CHANGE, C_SWEEP, C_REPEAT) + ((C_LAST,) if own_last else ()):
        rows[:, c] = NEVER
    rows[:, C_PERIOD] = 0


class SweepMask:
    """Stage 1b: which kept events are on swept pixels.

    ``sweep_us``: half the shortest ON/OFF interval (``Resolved.highpass_min_us``); ``hold_max_us``:
    the transmission-gap threshold t_off + (G + G_T) / 2 (the longest blade-pass interval taken as
    periodic); ``spread_us``: the sensor's latency jitter bound (config ``sweep_spread_us``): a
    sweep of repeats farther apart than that ends at the pixel's next polarity change.

    ``rows`` None: the mask keeps a table of its own and ``run(ev, keep) -> clutter`` applies the
    rule. ``rows``: the filter's pixel state (``filters.PixelState(..., ncol=NCOL)``), whose
    columns ``C_CHANGE`` .. ``C_REPEAT`` the mask initialises; the filter kernel then applies the rule
    (``filters.filter_events(..., sweep=mask)``, ``prepare`` before each call)."""

    def __init__(self, width: int, height: int, sweep_us: int, hold_max_us: int, repeats: bool = True,
                 rows: np.ndarray | None = None, spread_us: int = SPREAD_US):
        self.width, self.height = width, height
        self.sweep_us, self.hold_max_us = int(sweep_us), int(hold_max_us)
        self.spread_us = int(spread_us)
        self.repeats = bool(repeats)
        self.own = rows is None
        self.state = aligned_rows(width * height, NCOL) if self.own else rows
        if self.state.shape != (width * height, NCOL):
            raise ValueError(f"the sweep rule needs {NCOL} int32 columns per pixel, not {self.state.shape}")
        init_columns(self.state, self.own)
        self.base: int | None = None  # µs: state times are relative to it
        self.swept_events = 0

    def prepare(self, t_first: int, t_last: int) -> np.ndarray:
        """Before a call's events (``t_first`` .. ``t_last``): the base set or moved up; returns the
        kernel's parameter record."""
        if self.base is None:
            self.base = int(t_first)
        if int(t_last) - self.base > REBASE_AFTER:
            self._rebase(int(t_first))
        prm = np.empty(NWPARAM, dtype=np.int64)
        prm[W_BASE], prm[W_SWEEP_US], prm[W_HOLD_MAX_US] = self.base, self.sweep_us, self.hold_max_us
        prm[W_REPEATS], prm[W_SPREAD_US] = int(self.repeats), self.spread_us
        return prm

    def _rebase(self, t_first: int) -> None:
        """Move the base to ``t_first`` (times stay exact but for those older than FLOOR)."""
        shift = int(t_first) - self.base
        cols = ((C_CHANGE, 2), (C_SWEEP, 1), (C_REPEAT, 2)) + (((C_LAST, 1),) if self.own else ())
        for c, unit in cols:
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
        """The events (among ``keep``) on swept pixels (a mask of its own table only)."""
        if not self.own:
            raise ValueError("this mask's rule runs in the filter kernel (filters.filter_events(..., sweep=))")
        clutter = np.zeros(ev.size, dtype=np.bool_)
        if ev.size:
            t = ev["t"]
            prm = self.prepare(int(t[0]), int(t[-1]))
            _sweep_kernel(ev["x"], ev["y"], t, ev["p"], keep, self.width, self.height, prm, self.state,
                          self.state.reshape(-1), clutter)
            self.swept_events += int(clutter.sum())
        return clutter
