"""``dtype.concat_events`` (event arrays joined as bytes, for speed) gives exactly ``np.concatenate``:
the same dtype and values, for any split of an event array (empty parts too), and falls back to
``np.concatenate`` for what it does not cover (strided views, mixed dtypes). No timing here."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings, strategies as st

from npulse.host.events.dtype import EVENT_DTYPE, concat_events


def _events(rng, n):
    ev = np.empty(n, dtype=EVENT_DTYPE)
    ev["x"], ev["y"] = rng.integers(0, 65536, n), rng.integers(0, 65536, n)
    ev["t"], ev["p"] = rng.integers(-(2**62), 2**62, n), rng.integers(0, 2, n)
    return ev


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**31), st.integers(0, 300), st.lists(st.integers(0, 300), max_size=5))
def test_concat_events_equals_numpy_concatenate(seed, n, cuts):
    ev = _events(np.random.default_rng(seed), n)
    parts = np.split(ev, sorted(min(c, n) for c in cuts))
    got, want = concat_events(parts), np.concatenate(parts)
    assert got.dtype == want.dtype == EVENT_DTYPE and got.shape == want.shape
    assert np.array_equal(got, want) and got.tobytes() == want.tobytes()
    got[:1] = 0  # a new array: the parts are not changed through it
    assert np.array_equal(np.concatenate(parts), want)


def test_concat_events_falls_back_for_strided_and_mixed_parts():
    ev = _events(np.random.default_rng(1), 40)
    strided = [ev[::2], ev[1::3]]
    assert np.array_equal(concat_events(strided), np.concatenate(strided))
    aligned = ev[:4].astype(np.dtype(EVENT_DTYPE.descr, align=True))  # same fields, padded: numpy's rules
    mixed = [ev[:3], aligned]
    want = np.concatenate(mixed)
    got = concat_events(mixed)
    assert got.dtype == want.dtype and np.array_equal(got, want)
    plain = [np.arange(3), np.arange(4)]
    assert np.array_equal(concat_events(plain), np.concatenate(plain))
    assert np.array_equal(concat_events([ev[:5]]), ev[:5])
