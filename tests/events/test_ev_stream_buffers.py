"""The streamed RAW readers (EVT 3.0, EVT 2.0) read each block into one buffer and reuse a chunk's
output buffer once nothing refers to it (``rawwords._ChunkPool``): chunks a consumer keeps stay as
they were, the chunks equal the whole file's events, and a consumer that drops its chunks makes no
new buffers. The out-of-geometry count is one pass (``stream._outside``) with numpy's rule, and the RAW
word kernels' count while decoding gives the same."""

from __future__ import annotations

import weakref

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from npulse.host.events.bench import synthetic_events
from npulse.host.events.dtype import EVENT_DTYPE
from npulse.host.events.open import iter_events, read_events, write_events
from npulse.host.events.stream import _outside


@pytest.fixture(scope="module")
def raws(tmp_path_factory):
    d = tmp_path_factory.mktemp("bufs")
    ev = synthetic_events(60_000, seed=3)
    paths = {}
    for fmt in ("evt3", "evt2"):
        paths[fmt] = d / f"{fmt}.raw"
        write_events(paths[fmt], ev, fmt=fmt, geometry=(1280, 720))
    return ev, paths


@pytest.mark.parametrize("fmt", ["evt3", "evt2"])
def test_kept_chunks_are_never_overwritten(raws, fmt):
    ev, paths = raws
    with iter_events(paths[fmt], chunk_events=4096) as st:
        kept = list(st)  # every chunk held: no buffer may be reused
    assert len(kept) > 10
    assert np.array_equal(np.concatenate(kept), ev)


@pytest.mark.parametrize("fmt", ["evt3", "evt2"])
def test_dropped_chunks_reuse_their_buffers(raws, fmt):
    ev, paths = raws
    seen, copies, reused = [], [], 0
    with iter_events(paths[fmt], chunk_events=4096) as st:
        for c in st:
            reused += any(r() is c.base for r in seen)  # the very buffer of an earlier chunk
            if not any(r() is c.base for r in seen):
                seen.append(weakref.ref(c.base))
            copies.append(c.copy())
            del c  # the consumer lets go of the chunk
    assert np.array_equal(np.concatenate(copies), ev)
    assert len(copies) > 10 and reused >= len(copies) - 3, f"{reused} of {len(copies)} chunks in a reused buffer"


@pytest.mark.parametrize("fmt", ["evt3", "evt2"])
@settings(max_examples=15, deadline=None)
@given(keep_every=st.integers(1, 5), chunk=st.integers(16, 3000), tail=st.integers(0, 1))
def test_streamed_equals_whole_whatever_is_kept(raws, tmp_path_factory, fmt, keep_every, chunk, tail):
    """Chunks kept at random (views of them too) or dropped: all equal the whole file's events, also
    with a truncated tail byte (counted the same)."""
    ev, paths = raws
    path = paths[fmt]
    if tail:
        path = tmp_path_factory.mktemp("tail") / "t.raw"
        path.write_bytes(paths[fmt].read_bytes() + b"\x01")
    whole, meta_w = read_events(path, fmt=fmt)
    held, parts = [], []
    with iter_events(path, chunk_events=chunk, fmt=fmt) as st:
        for i, c in enumerate(st):
            parts.append(c.copy())
            if i % keep_every == 0:
                held.append((c[1:], parts[-1][1:]))  # a view kept: its buffer must stay as it is
        meta_s = st.meta
    for view, want in held:
        assert np.array_equal(view, want)
    assert np.array_equal(np.concatenate(parts), whole)
    assert meta_s["anomalies"] == meta_w["anomalies"]
    assert meta_s["first_anomaly_offset"] == meta_w["first_anomaly_offset"]


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31), st.integers(0, 200), st.integers(1, 40), st.integers(1, 40))
def test_outside_count_is_the_numpy_rule(seed, n, w, h):
    rng = np.random.default_rng(seed)
    ev = np.zeros(n, dtype=EVENT_DTYPE)
    ev["x"] = rng.integers(0, w + 3, n)
    ev["y"] = rng.integers(0, h + 3, n)
    bad = (ev["x"] >= w) | (ev["y"] >= h)
    count, first = _outside(ev["x"], ev["y"], w, h)
    assert count == np.count_nonzero(bad)
    assert first == (int(np.flatnonzero(bad)[0]) if bad.any() else -1)


def _runs(seed: int, n_runs: int, w: int, h: int) -> np.ndarray:
    """Events in runs along a row (the EVT 3.0 writer makes vectors of them), some crossing x = w,
    some on rows >= h, sorted by t."""
    rng = np.random.default_rng(seed)
    parts = []
    t = 0
    for _ in range(n_runs):
        k = int(rng.integers(1, 25))
        x0 = int(rng.integers(max(0, w - 30), w + 10))
        e = np.zeros(k, dtype=EVENT_DTYPE)
        e["x"] = x0 + np.sort(rng.choice(40, k, replace=False))
        e["y"] = rng.integers(0, h + 3)
        e["p"] = rng.integers(0, 2)
        t += int(rng.integers(0, 3))
        e["t"] = t
        parts.append(e)
    return np.concatenate(parts) if parts else np.zeros(0, dtype=EVENT_DTYPE)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31), st.integers(0, 60), st.integers(1, 1300), st.integers(1, 40),
       st.sampled_from(["evt3", "evt2"]))
def test_word_kernels_count_out_of_geometry_as_the_numpy_rule(tmp_path_factory, seed, n_runs, w, h, fmt):
    """The RAW readers count the events outside the stated geometry while decoding (the word
    kernels' ``geo`` record, vectors crossing x = width included): the same count and first event
    as ``count_out_of_geometry``'s pass (numpy's rule), whole and streamed in chunks of 16."""
    ev = _runs(seed, n_runs, w, h)
    p = tmp_path_factory.mktemp("geo") / f"g.{fmt}.raw"
    write_events(p, ev, fmt=fmt, geometry=(w, h))
    got, meta = read_events(p)
    assert np.array_equal(got, ev)
    bad = (got["x"] >= w) | (got["y"] >= h)
    assert meta["anomalies"].get("out_of_geometry", 0) == np.count_nonzero(bad)
    want = None
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        want = {"event": i, "x": int(got["x"][i]), "y": int(got["y"][i])}
    assert meta.get("first_out_of_geometry") == want
    with iter_events(p, chunk_events=16) as s:
        s.read_all()
        assert s.meta["anomalies"].get("out_of_geometry", 0) == np.count_nonzero(bad)
        assert s.meta.get("first_out_of_geometry") == want
        assert s.meta["first_anomaly_offset"] == meta["first_anomaly_offset"]
