"""Fuzz every reader: random bytes after a valid header, random truncation, bit flips.

Property: read_events returns events of EVENT_DTYPE or raises EventFileError, nothing else; and
streaming in small chunks gives the same events (or the same kind of error).
"""

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from _evhelpers import DVX, EVT2_HEADER, EVT3_HEADER, SPARKLERS
from npulse.host.events import EVENT_DTYPE, EventFileError, iter_events, read_events, write_events
from npulse.host.events.bench import synthetic_events

def _examples(default: int) -> int:
    """NPULSE_FUZZ_EXAMPLES overrides; the project's "long" hypothesis profile means 1000."""
    long = os.environ.get("NPULSE_HYPOTHESIS") == "long"
    return int(os.environ.get("NPULSE_FUZZ_EXAMPLES", 1000 if long else default))


SETTINGS = settings(max_examples=_examples(40), deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow])


def _valid_files():
    ev = synthetic_events(3000, seed=5)
    return ev


def _probe(path, fmt=None):
    try:
        got, meta = read_events(path, fmt=fmt)
    except EventFileError as e:
        whole_err = e
        got = None
    else:
        whole_err = None
        assert got.dtype == EVENT_DTYPE and got.ndim == 1
        assert isinstance(meta, dict)
    try:
        streamed = iter_events(path, chunk_events=16, fmt=fmt).read_all()
    except EventFileError as e:
        assert whole_err is not None, f"stream raised {e!r}, whole read did not"
        return
    assert whole_err is None, f"whole read raised {whole_err!r}, stream did not"
    assert np.array_equal(streamed, got)


@pytest.fixture(scope="module")
def valid(tmp_path_factory):
    d = tmp_path_factory.mktemp("valid")
    ev = _valid_files()
    files = {}
    for name, fmt in [("v.raw", "evt3"), ("v2.raw", "evt2"), ("v.dat", "dat"), ("v.npy", "npy"),
                      ("v.csv", "csv")]:
        write_events(d / name, ev[:400] if fmt == "csv" else ev, fmt=fmt)
        files[fmt] = (d / name).read_bytes()
    files["evt2_real"] = SPARKLERS.read_bytes()[:6000]
    files["aedat4"] = DVX.read_bytes()
    return files


FORMATS = ["evt3", "evt2", "dat", "npy", "csv", "evt2_real", "aedat4"]
EXT = {"evt3": ".raw", "evt2": ".raw", "dat": ".dat", "npy": ".npy", "csv": ".csv",
       "evt2_real": ".raw", "aedat4": ".aedat4"}


@SETTINGS
@given(fmt=st.sampled_from(FORMATS), cut=st.floats(0, 1))
def test_random_truncation(tmp_path, valid, fmt, cut):
    data = valid[fmt]
    p = tmp_path / ("t" + EXT[fmt])
    p.write_bytes(data[: int(len(data) * cut)])
    _probe(p)


@SETTINGS
@given(fmt=st.sampled_from(FORMATS), flips=st.lists(st.tuples(st.floats(0, 1),
                                                               st.integers(0, 7)),
                                                     min_size=1, max_size=8))
def test_bit_flips(tmp_path, valid, fmt, flips):
    data = bytearray(valid[fmt])
    for where, bit in flips:
        data[min(int(where * len(data)), len(data) - 1)] ^= 1 << bit
    p = tmp_path / ("f" + EXT[fmt])
    p.write_bytes(bytes(data))
    _probe(p)


HEADERS = {
    "evt3": EVT3_HEADER, "evt2": EVT2_HEADER, "dat": b"% Version 2\n% Width 9\n\x0c\x08",
    "npy": None, "csv": b"x,y,t,p\n", "aedat4": None,
}


@SETTINGS
@given(fmt=st.sampled_from(list(HEADERS)), junk=st.binary(max_size=3000))
def test_random_bytes_after_valid_header(tmp_path, valid, fmt, junk):
    if fmt == "npy":  # keep the real NPY header, replace the data
        data = valid["npy"]
        head = data[: len(data) - 3000 * 13]
    elif fmt == "aedat4":  # keep magic + IOHeader of the real file, then junk packets
        data = valid["aedat4"]
        head = data[: 18 + int.from_bytes(data[14:18], "little")]
    else:
        head = HEADERS[fmt]
    p = tmp_path / ("j" + EXT[fmt])
    p.write_bytes(head + junk)
    _probe(p)


@SETTINGS
@given(junk=st.binary(max_size=2000), ext=st.sampled_from([".raw", ".dat", ".csv", ".npy",
                                                          ".aedat4", ".bin", ""]),
       lead=st.sampled_from([b"", b"%", b"% evt 3.0\n", b"\x93NUMPY", b"#!AER-DAT4.0\r\n",
                             b"x,y,t,p\n"]))
def test_random_bytes_any_format(tmp_path, junk, ext, lead):
    p = tmp_path / ("r" + ext)
    p.write_bytes(lead + junk)
    _probe(p)
