"""dv-processing EventStores built from numpy through AEDAT 4.0 segment files (host/sources/dvstore.py):
bit-identical, cut into segments by the rule, checked, the temporary folder removed."""

from __future__ import annotations

import os

import numpy as np
import pytest

from npulse.host.events.dtype import make_events
from npulse.host.sources.errors import SourceError
from npulse.host.sources.packets import concat_events, packets

pytest.importorskip("dv_processing")

from npulse.host.sources.dvstore import StoreMaker  # noqa: E402


def _events(seed: int, n: int, span_us: int, w: int, h: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.sort(rng.integers(5_000_000_000, 5_000_000_000 + span_us, n))  # large absolute times
    return make_events(rng.integers(0, w, n), rng.integers(0, h, n), t, rng.integers(0, 2, n))


@pytest.mark.parametrize("seed", [0, 1])
def test_stores_are_bit_identical_and_cut_by_the_rule(seed):
    w, h = 640, 480
    ev = _events(seed, 40_000, 30_000, w, h)
    ev["x"][0], ev["y"][0] = w - 1, h - 1  # the corner pixel survives int16
    parts = list(packets([ev[:17_000], ev[17_000:]], 1000))  # a packet spans the two chunks
    with StoreMaker((w, h), max_events=5_000, max_packets=4) as m:
        out = list(m.stores(parts))
        assert m.last_path and not os.path.exists(m.last_path)  # each segment file removed once read
        got = np.concatenate([s.numpy() for _, s in out])
        # segments: cut before a packet that would pass 5000 events or a 5th packet
        n_seg, n, k = 0, 0, 0
        for p in parts:
            if k and (n + len(p) > 5_000 or k >= 4):
                n_seg, n, k = n_seg + 1, 0, 0
            n, k = n + len(p), k + 1
        assert m.segments == n_seg + 1 > 1
    assert [len(p) for p, _ in out] == [s.size() for _, s in out] == [len(p) for p in parts]
    assert len(got) == len(ev)
    assert (got["timestamp"] == ev["t"]).all() and (got["x"] == ev["x"]).all() and (got["y"] == ev["y"]).all()
    assert ((got["polarity"] > 0) == (ev["p"] > 0)).all()


def test_event_outside_the_geometry_is_an_error():
    ev = _events(2, 100, 1000, 64, 32)
    ev["x"][5] = 64
    with StoreMaker((64, 32)) as m, pytest.raises(SourceError, match="64x32"):
        list(m.stores([ev]))
    with pytest.raises(SourceError, match="int16"):
        StoreMaker((40_000, 10))


def test_concat_events_is_numpy_concatenate():
    a, b = _events(3, 1000, 500, 100, 100), _events(4, 10, 500, 100, 100)
    assert concat_events([a, b]).tobytes() == np.concatenate([a, b]).tobytes()
    assert concat_events([a]) is a
