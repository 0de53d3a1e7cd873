"""A chunk's event times (µs) and whether they are in time order, for ``Receiver.feed``'s step cuts.

``chunk_view`` and ``first_at`` (what the receiver uses): the times left in the records as a view,
a read-only order check in one pass, and step cuts by a binary search at any stride (no copy at
all). ``chunk_times``: a contiguous int64 copy and the order in one pass over the records (numpy's
strided copy of the ``t`` field and a comparison of the copy with itself shifted take two passes
and a temporary array), for time fields other than the project's int64."""

from __future__ import annotations

import numpy as np
from numba import njit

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


def chunk_times(ev: np.ndarray) -> tuple[np.ndarray, bool]:
    """(``ev["t"]`` as a contiguous int64 array, whether those times never decrease)."""
    t = np.empty(ev.size, dtype=np.int64)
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
