"""``chunktimes``: the receiver's one-pass copy of a chunk's times and its order check give what
numpy's two passes gave; the view and the binary search the receiver uses give numpy's copy and searchsorted."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings, strategies as st

from npulse.host.events.dtype import EVENT_DTYPE
from npulse.host.receiver.chunktimes import chunk_times


def _ev(times):
    ev = np.zeros(len(times), dtype=EVENT_DTYPE)
    ev["t"] = times
    return ev


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(-(2**62), 2**62), max_size=40), st.booleans(), st.booleans())
def test_times_and_order_as_numpy(times, sort, strided):
    if sort:
        times = sorted(times)
    ev = _ev(times)
    if strided:
        ev = ev[::2]
    t, in_order = chunk_times(ev)
    want = np.ascontiguousarray(ev["t"])
    assert t.dtype == np.int64 and t.flags.c_contiguous and np.array_equal(t, want)
    assert in_order == (want.size < 2 or not np.any(want[1:] < want[:-1]))


def test_other_time_types_and_aligned_records():
    ev = np.zeros(4, dtype=[("x", "<u2"), ("y", "<u2"), ("t", "<i4"), ("p", "i1")])
    ev["t"] = [3, 1, 2, 2]
    t, ok = chunk_times(ev)
    assert t.tolist() == [3, 1, 2, 2] and t.dtype == np.int64 and not ok
    al = np.zeros(3, dtype=np.dtype([("x", "<u2"), ("y", "<u2"), ("t", "<i8"), ("p", "i1")], align=True))
    al["t"] = [5, 5, 6]
    assert chunk_times(al)[1] and chunk_times(al)[0].tolist() == [5, 5, 6]


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(-(2**62), 2**62), max_size=40), st.booleans(), st.booleans(),
       st.lists(st.integers(-(2**62), 2**62), max_size=5))
def test_chunk_view_and_first_at_as_numpy(times, sort, strided, values):
    """What the receiver uses: the times as a view of the records, their order, and the step cuts
    by a binary search at any stride: the same as numpy's copy, comparison and searchsorted."""
    from npulse.host.receiver.chunktimes import chunk_view, first_at

    if sort:
        times = sorted(times)
    ev = _ev(times)
    if strided:
        ev = ev[::2]
    t, in_order = chunk_view(ev)
    want = np.ascontiguousarray(ev["t"])
    assert np.shares_memory(t, ev) or t.size == 0
    assert np.array_equal(t, want) and in_order == (want.size < 2 or not np.any(want[1:] < want[:-1]))
    if in_order:
        for v in values + [int(x) for x in want[:3]] + [int(x) + 1 for x in want[-2:]]:
            assert first_at(t, v) == int(np.searchsorted(want, v, side="left"))
