"""Write -> read round trips are exact (hypothesis), whole-file and streamed."""

import os

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from _evhelpers import sorted_events
from npulse.host.events import iter_events, read_events, write_events

def _examples(default: int) -> int:
    """NPULSE_FUZZ_EXAMPLES overrides; the project's "long" hypothesis profile means 1000."""
    long = os.environ.get("NPULSE_HYPOTHESIS") == "long"
    return int(os.environ.get("NPULSE_FUZZ_EXAMPLES", 1000 if long else default))


SETTINGS = settings(max_examples=_examples(60), deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow])


def _check(path, events, fmt=None, chunk=16):
    write_events(path, events, fmt=fmt)
    got, meta = read_events(path)
    assert got.dtype == events.dtype
    assert np.array_equal(got, events)
    assert meta["first_anomaly_offset"] is None, meta["anomalies"]
    assert np.array_equal(iter_events(path, chunk_events=chunk).read_all(), events)
    return meta


@SETTINGS
@given(events=sorted_events(), chunk=st.sampled_from([16, 31, 4096]))
def test_evt3_round_trip(tmp_path, events, chunk):
    _check(tmp_path / "a.raw", events, chunk=chunk)


@SETTINGS
@given(events=sorted_events())
def test_evt2_round_trip(tmp_path, events):
    meta = _check(tmp_path / "a.raw", events, fmt="evt2")
    assert meta["format"] == "evt2"


@SETTINGS
@given(events=sorted_events(max_xy=16384, big_start=False, max_gap_exp=30))
def test_dat_round_trip(tmp_path, events):
    if len(events) and events["t"][0] >= 1 << 32:
        events["t"] -= events["t"][0]
    _check(tmp_path / "a.dat", events)


@SETTINGS
@given(events=sorted_events(max_xy=65536, max_groups=10))
def test_npy_csv_round_trip(tmp_path, events):
    _check(tmp_path / "a.npy", events)
    _check(tmp_path / "a.csv", events)


def test_evt3_writer_uses_vectors(tmp_path):
    from _evhelpers import ev
    e = ev([(10 + i, 5, 100, 1) for i in range(30)] + [(3, 5, 100, 0)])
    p = tmp_path / "v.raw"
    write_events(p, e)
    _, meta = read_events(p)
    words = np.fromfile(p, dtype="<u2", offset=meta["data_offset"])
    types = [int(w) >> 12 for w in words]
    assert 0x3 in types and 0x4 in types and 0x5 in types and 0x2 in types
    assert len(words) < 12
    text = p.read_bytes()[: meta["data_offset"]].decode()
    assert text.startswith("% evt 3.0\n") and text.endswith("% end\n")
    assert "% format EVT3;height=6;width=40\n" in text and "% geometry 40x6\n" in text


def test_evt3_writer_in_pieces_equals_whole(tmp_path):
    from npulse.host.events import Evt3Writer
    from npulse.host.events.bench import synthetic_events
    e = synthetic_events(5000, seed=9)
    e["t"][2500:] += 40_000_000  # a gap past 2^24 µs between two write() calls
    p = tmp_path / "w.raw"
    with Evt3Writer(p, geometry=(1280, 720)) as w:
        for s in range(0, len(e), 777):
            w.write(e[s:s + 777])
    got, meta = read_events(p)
    assert np.array_equal(got, e) and meta["geometry"] == [1280, 720]


def test_writers_refuse_what_they_cannot_hold(tmp_path):
    import pytest
    from _evhelpers import ev
    from npulse.host.events import EventValueError
    for bad in (ev([(0, 0, 5, 0), (0, 0, 4, 0)]), ev([(2048, 0, 5, 0)]), ev([(0, 0, -1, 0)])):
        for fmt in ("evt3", "evt2"):
            with pytest.raises(EventValueError):
                write_events(tmp_path / "a.raw", bad, fmt=fmt)
    with pytest.raises(EventValueError):
        write_events(tmp_path / "a.raw", np.zeros(3))
