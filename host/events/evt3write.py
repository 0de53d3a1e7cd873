"""Prophesee RAW EVT 3.0 writer (see evt3.py for the word layout).

Header: ``% evt 3.0``, ``% format EVT3;height=H;width=W``, ``% geometry WxH``, ``% generator
npulse``, then ``% end``. Events must be sorted by t (non-decreasing), with 0 <= x, y < 2048 and
t >= 0. Encoding rules, so that every reader path is exercised and the result reads back exactly:

- time: TIME_HIGH whenever t >> 12 changes, followed by TIME_LOW; otherwise TIME_LOW whenever the
  low 12 bits change. Consecutive TIME_HIGH words never step more than 2047 x 4096 µs, so that the
  reader can tell a wrap from a step back: a larger gap (including the start, when the first event
  is past 2^24 µs) is bridged with intermediate TIME_HIGH words (one per 8.4 s of gap).
- If the first event is at or past 2^34 µs (4.8 h, e.g. Unix time), the multiple of 2^24 µs below
  it is written as ``% npulse_time_offset_us N`` and subtracted from the encoded times (npulse's
  reader adds it back; other readers see times relative to N).
- EVT_ADDR_Y whenever y changes.
- A run of consecutive events (in input order) with equal t, y and p and increasing x becomes
  VECT_BASE_X + VECT_12 / VECT_8 words (VECT_8 when the window's mask fits in 8 bits, a new
  VECT_BASE_X when the next x is 12 or more past the window); a lone event is EVT_ADDR_X.
"""

from __future__ import annotations

import os

import numpy as np
from numba import njit

from .dtype import as_events
from .errors import EventFileError, EventValueError
from .rawheader import TIME_OFFSET_KEY, format_header

OFFSET_THRESHOLD = 1 << 34
MAX_HIGH_STEP = 2047
MAX_RAMP_WORDS = 1 << 26  # refuse gaps that would need more TIME_HIGH words (> 17 years)


@njit(cache=True, nogil=True)
def encode_evt3(x, y, t, p, out, st):
    """Encode sorted events into out (uint16); st = [cur_high, cur_low, cur_y] (-1 = unset)."""
    n = x.shape[0]
    cur_high = st[0]
    cur_low = st[1]
    cur_y = st[2]
    cap = out.shape[0]
    nw = 0
    i = 0
    while i < n:
        ti = t[i]
        target = ti >> 12
        fresh = False
        while cur_high != target:
            if cur_high < 0:
                new = min(target, 4095)
            else:
                new = min(target, cur_high + 2047)
            if nw >= cap:
                return -1
            out[nw] = 0x8000 | (new & 0xFFF)
            nw += 1
            cur_high = new
            fresh = True
        lo = ti & 0xFFF
        if nw + 4 > cap:
            return -1
        if fresh or lo != cur_low:
            out[nw] = 0x6000 | lo
            nw += 1
            cur_low = lo
        yi = y[i]
        if yi != cur_y:
            out[nw] = yi
            nw += 1
            cur_y = yi
        pi = p[i]
        j = i + 1
        while j < n and t[j] == ti and y[j] == yi and p[j] == pi and x[j] > x[j - 1]:
            j += 1
        if nw + 2 * (j - i) > cap:
            return -1
        if j - i == 1:
            out[nw] = 0x2000 | (pi << 11) | x[i]
            nw += 1
        else:
            base = np.int64(x[i])
            out[nw] = 0x3000 | (pi << 11) | base
            nw += 1
            k = i
            while k < j:
                if x[k] >= base + 12:
                    base = np.int64(x[k])
                    out[nw] = 0x3000 | (pi << 11) | base
                    nw += 1
                m = 0
                while k < j and x[k] < base + 12:
                    m |= 1 << (x[k] - base)
                    k += 1
                if m < 256:
                    out[nw] = 0x5000 | m
                    base += 8
                else:
                    out[nw] = 0x4000 | m
                    base += 12
                nw += 1
        i = j
    st[0] = cur_high
    st[1] = cur_low
    st[2] = cur_y
    return nw


def _check_events(events: np.ndarray, last_t: int | None, limit_xy: int) -> np.ndarray:
    try:
        events = as_events(np.asarray(events))
    except ValueError as e:
        raise EventValueError(str(e)) from None
    if events.ndim != 1:
        raise EventValueError("events must be a 1-D array")
    if not len(events):
        return events
    x, y, t = events["x"], events["y"], events["t"]
    if int(x.max()) >= limit_xy or int(y.max()) >= limit_xy:
        raise EventValueError(f"x and y must be below {limit_xy} for this format")
    if int(t.min()) < 0:
        raise EventValueError("t must be >= 0")
    if np.any(t[1:] < t[:-1]) or (last_t is not None and int(t[0]) < last_t):
        raise EventValueError("events must be sorted by t (non-decreasing)")
    return events


def _ramp_words(hi: np.ndarray, prev: int, first_max: int, step: int) -> int:
    """Upper bound on the time-high words needed for the high parts ``hi`` after ``prev``."""
    total = 0
    if prev < 0:
        total += 1 + max(0, -(-(int(hi[0]) - first_max) // step))
        prev = int(hi[0])
    d = np.diff(hi, prepend=np.int64(prev))
    total += int(np.sum((d + step - 1) // step))
    return total


class Evt3Writer:
    """Write events to an EVT 3.0 RAW file chunk by chunk (bounded memory).

    ``geometry`` is ``(width, height)`` for the header (omitted when None); ``header`` extra
    ``KEY VALUE`` lines. Use as a context manager or call ``close()``.
    """

    chunk = 1 << 20

    def __init__(self, path, geometry: tuple[int, int] | None = None, header=()):
        self.path = os.fspath(path)
        self.geometry = geometry
        self.extra = list(header)
        try:
            self._f = open(self.path, "wb")
        except OSError as e:
            raise EventFileError(self.path, 0, f"cannot write: {e.strerror or e}") from None
        self._state = np.full(3, -1, dtype=np.int64)
        self._offset = None
        self._last_t = None
        self.n_events = 0

    def _header(self, offset: int) -> None:
        lines = ["evt 3.0"]
        if self.geometry is not None:
            w, h = (int(v) for v in self.geometry)
            lines += [f"format EVT3;height={h};width={w}", f"geometry {w}x{h}"]
        else:
            lines.append("format EVT3")
        lines.append("generator npulse")
        if offset:
            lines.append(f"{TIME_OFFSET_KEY} {offset}")
        lines += self.extra
        self._f.write(format_header(lines))
        self._offset = offset

    def write(self, events: np.ndarray) -> None:
        events = _check_events(events, self._last_t, 2048)
        if not len(events):
            return
        if self._offset is None:
            t0 = int(events["t"][0])
            self._header(((t0 >> 24) << 24) if t0 >= OFFSET_THRESHOLD else 0)
        for s in range(0, len(events), self.chunk):
            self._write_chunk(events[s:s + self.chunk])
        self._last_t = int(events["t"][-1])
        self.n_events += len(events)

    def _write_chunk(self, ev: np.ndarray) -> None:
        t = ev["t"] - self._offset
        hi = t >> 12
        ramp = _ramp_words(hi, int(self._state[0]), 4095, MAX_HIGH_STEP)
        if ramp > MAX_RAMP_WORDS:
            raise EventValueError("time gap too large for EVT 3.0 TIME_HIGH words")
        out = np.empty(4 * len(ev) + ramp + 16, dtype=np.uint16)
        x = np.ascontiguousarray(ev["x"]).astype(np.int64)
        y = np.ascontiguousarray(ev["y"]).astype(np.int64)
        p = np.ascontiguousarray(ev["p"]).astype(np.int64)
        nw = encode_evt3(x, y, np.ascontiguousarray(t), p, out, self._state)
        if nw < 0:
            raise AssertionError("EVT 3.0 encoder output bound exceeded")
        out[:nw].astype("<u2", copy=False).tofile(self._f)

    def close(self) -> None:
        if self._f.closed:
            return
        if self._offset is None:
            self._header(0)
        self._f.close()

    def __enter__(self) -> "Evt3Writer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def infer_geometry(events: np.ndarray) -> tuple[int, int] | None:
    if not len(events):
        return None
    return int(events["x"].max()) + 1, int(events["y"].max()) + 1


def write_evt3(path, events: np.ndarray, geometry: tuple[int, int] | None = None, header=()) -> None:
    """Write ``events`` (sorted by t) to an EVT 3.0 RAW file; geometry defaults to max x/y + 1."""
    events = np.asarray(events)
    if geometry is None and events.dtype.names:
        try:
            geometry = infer_geometry(as_events(events))
        except ValueError as e:
            raise EventValueError(str(e)) from None
    with Evt3Writer(path, geometry=geometry, header=header) as w:
        w.write(events)
