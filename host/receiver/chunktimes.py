"""A chunk's event times as a contiguous int64 array (µs) and whether they are in time order, in one
pass over its records (``Receiver.feed``: the receiver keeps the contiguous times beside each
chunk for its step cuts; numpy's strided copy of the ``t`` field and a comparison of the whole
copy with itself shifted took two passes and a temporary array of the chunk's length). The times
go to buffers reused once nothing refers to them any more (``TimesPool``), which saves the page
faults of a fresh 8 MB array per 1 M-event chunk (the reader's ``rawwords._ChunkPool`` does the same).

``chunk_view`` and ``first_at`` (what the receiver uses now): the times left in the records, a
read-only order check, and step cuts by a binary search at any stride (no copy at all)."""

from __future__ import annotations

import sys

import numpy as np
from numba import njit

_FREE_REFS = 3  # sys.getrefcount of a pool buffer that nothing outside the pool refers to


@njit(cache=True, nogil=True)
def _times(ev, t):
    """Copy ``ev[i].t`` to ``t[i]``; returns whether no time is smaller than the one before it."""
    in_order = True
    prev = ev[0].t if ev.size else 0
    for i in range(ev.size):
        ti = ev[i].t
        t[i] = ti
        in_order &= ti >= prev
        prev = ti
    return in_order


class TimesPool:
    """int64 buffers for the times of the chunks one receiver holds; a buffer is written again only
    when no array refers to it (the receiver dropped every view of it)."""

    def __init__(self, most: int = 2):
        self.most = most
        self.bufs: list[np.ndarray] = []

    def take(self, n: int) -> np.ndarray:
        for b in self.bufs:
            if b.size >= n and sys.getrefcount(b) <= _FREE_REFS:  # the list's reference, the loop's, the call's
                return b[:n]
        b = np.empty(max(n, 1024), dtype=np.int64)
        if len(self.bufs) < self.most:
            self.bufs.append(b)
        elif self.bufs:  # keep the largest ones
            small = min(range(len(self.bufs)), key=lambda i: self.bufs[i].size)
            if self.bufs[small].size < b.size:
                self.bufs[small] = b
        return b[:n]


def chunk_times(ev: np.ndarray, pool: TimesPool | None = None) -> tuple[np.ndarray, bool]:
    """(``ev["t"]`` as a contiguous int64 array, whether those times never decrease)."""
    t = pool.take(ev.size) if pool is not None else np.empty(ev.size, dtype=np.int64)
    if ev.ndim != 1 or ev.dtype.fields is None or ev.dtype.fields["t"][0] != np.int64:
        t[:] = ev["t"]
        return t, bool(ev.size < 2 or not np.any(t[1:] < t[:-1]))
    return t, bool(_times(ev, t))


@njit(cache=True, nogil=True)
def _in_order(ev):
    """Whether no ``ev[i].t`` is smaller than the one before it (one read-only pass)."""
    in_order = True
    prev = ev[0].t if ev.size else 0
    for i in range(ev.size):
        ti = ev[i].t
        in_order &= ti >= prev
        prev = ti
    return in_order


@njit(cache=True, nogil=True)
def _first_at(t, value):
    """``np.searchsorted(t, value, side="left")`` for ascending ``t`` of any stride: the first index
    whose time is at or after ``value`` (``t.size`` when none)."""
    lo, hi = 0, t.size
    while lo < hi:
        mid = (lo + hi) >> 1
        if t[mid] < value:
            lo = mid + 1
        else:
            hi = mid
    return lo


def chunk_view(ev: np.ndarray) -> tuple[np.ndarray, bool]:
    """(``ev["t"]``, whether those times never decrease): the times as a view of the records (no
    copy; ``first_at`` cuts them at any stride, where ``np.searchsorted`` would copy a strided
    array whole on every call), the order checked in one read-only pass. ``Receiver.feed`` uses
    it: no 8-byte write per event and no buffer pool (``chunk_times`` wrote a contiguous copy,
    ~2.4 ns per event on bench-dense). Other dtypes: ``chunk_times``' contiguous int64 copy."""
    if ev.ndim != 1 or ev.dtype.fields is None or ev.dtype.fields["t"][0] != np.int64:
        return chunk_times(ev)
    return ev["t"], bool(_in_order(ev))


def first_at(t: np.ndarray, value: int) -> int:
    """The first index of ascending ``t`` (int64, any stride) whose time is at or after ``value``."""
    return int(_first_at(t, value))
