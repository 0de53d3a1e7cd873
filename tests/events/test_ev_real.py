"""The real recordings: exact counts and ranges (tests/data/events/README.md)."""

import hashlib

import numpy as np
import pytest

from npulse.host.events import iter_events, read_events
from npulse.host.events.evt3write import write_evt3


def test_fixture_provenance(sparklers, dvx):
    for path, prefix in [(sparklers, "e84afbecdc07d291"), (dvx, "b42f119af2548d43")]:
        assert hashlib.sha256(path.read_bytes()).hexdigest()[:16] == prefix


@pytest.fixture(scope="module")
def sparkler_events():
    from _evhelpers import SPARKLERS
    return read_events(SPARKLERS)


def test_sparklers_evt2(sparkler_events):
    ev, meta = sparkler_events
    assert meta["format"] == "evt2"
    assert len(ev) == 521_252
    assert (int(ev["t"].min()), int(ev["t"].max())) == (913_716_224, 913_812_095)
    assert (int(ev["x"].min()), int(ev["x"].max())) == (0, 639)
    assert (int(ev["y"].min()), int(ev["y"].max())) == (0, 479)
    assert round(100 * ev["p"].mean(), 1) == 35.7
    assert meta["geometry"] == [640, 480] and meta["geometry_source"] == "sensor"
    assert meta["first_anomaly_offset"] is None
    assert meta["header"]["plugin_name"] == "hal_plugin_gen3_fx3"


def test_sparklers_streamed(sparklers, sparkler_events):
    ev, _ = sparkler_events
    s = iter_events(sparklers, chunk_events=50_000)
    chunks = list(s)
    assert max(len(c) for c in chunks) <= 50_000
    assert np.array_equal(np.concatenate(chunks), ev)
    assert s.meta["n_events"] == 521_252 and s.meta["complete"]


def test_sparklers_to_evt3_identical(tmp_path, sparkler_events):
    ev, meta = sparkler_events
    p = tmp_path / "sparklers_evt3.raw"
    write_evt3(p, ev, geometry=tuple(meta["geometry"]))
    ev3, meta3 = read_events(p)
    assert meta3["format"] == "evt3" and meta3["geometry"] == [640, 480]
    assert np.array_equal(ev3, ev)
    assert np.array_equal(iter_events(p, chunk_events=777).read_all(), ev)
    words = np.fromfile(p, dtype="<u2", offset=meta3["data_offset"])
    types = np.bincount(words >> 12, minlength=16)
    assert types[0x4] + types[0x5] > 0  # the vector paths are really used


def test_dvxplorer_aedat4(dvx):
    ev, meta = read_events(dvx)
    assert meta["format"] == "aedat4"
    assert len(ev) == 111_954
    assert round(100 * ev["p"].mean(), 1) == 49.1
    assert (int(ev["t"].min()), int(ev["t"].max())) == (1_605_537_493_718_345,
                                                          1_605_537_494_308_262)
    assert meta["geometry"] == [320, 240]
    assert int(ev["x"].max()) < 320 and int(ev["y"].max()) < 240
    assert meta["skipped"]["imus"] > 0
    assert np.array_equal(iter_events(dvx, chunk_events=1000).read_all(), ev)


def test_dvxplorer_to_evt3_uses_time_offset(tmp_path, dvx):
    ev, _ = read_events(dvx)
    p = tmp_path / "dvx.raw"
    write_evt3(p, ev, geometry=(320, 240))
    got, meta = read_events(p)
    assert np.array_equal(got, ev)
    assert int(meta["header"]["npulse_time_offset_us"]) % (1 << 24) == 0
