"""DAT, NPY and CSV readers and writers; dtype conversion; format detection."""

import numpy as np
import pytest

from _evhelpers import ev
from npulse.host.events import (EVENT_DTYPE, CorruptFileError, EventFileError, EventValueError,
                                TruncatedFileError, UnsupportedFormatError, as_events,
                                detect_format, iter_events, read_events, write_events)

E = ev([(1, 2, 10, 1), (3, 4, 10, 0), (65535, 65535, 1 << 40, 1)])


# --- dtype --------------------------------------------------------------------------------
def test_as_events_converts_foreign_arrays():
    a = np.zeros(2, dtype=[("t", "<u8"), ("x", "<i4"), ("y", "<u2"), ("polarity", "i1")])
    a["t"] = [5, 6]
    a["x"] = [1, 2]
    a["polarity"] = [-1, 1]
    e = as_events(a)
    assert e.dtype == EVENT_DTYPE and list(e["p"]) == [0, 1] and list(e["t"]) == [5, 6]
    with pytest.raises(ValueError):
        a["x"][1] = -3
        as_events(a)
    with pytest.raises(ValueError):
        as_events(np.zeros(2, dtype=[("x", "f4"), ("y", "u2"), ("t", "i8"), ("p", "i1")]))
    with pytest.raises(ValueError):
        as_events(np.zeros(2, dtype=[("x", "u2"), ("y", "u2"), ("t", "f8"), ("p", "i1")]))
    with pytest.raises(ValueError):
        as_events(np.zeros(2, dtype=[("x", "u2"), ("y", "u2"), ("t", "i8")]))


# --- DAT ----------------------------------------------------------------------------------
def test_dat_round_trip_and_layout(tmp_path):
    e = ev([(1, 2, 10, 1), (16383, 16383, (1 << 32) + 5, 0), (0, 0, (1 << 32) + 4, 1)])
    e["t"][0] = (1 << 32) - 100
    p = tmp_path / "a.dat"
    write_events(p, e, geometry=(640, 480))
    got, meta = read_events(p)
    assert detect_format(p) == "dat"
    assert np.array_equal(got, e)
    assert meta["geometry"] == [640, 480] and meta["anomalies"]["time_backwards"] == 1
    raw = p.read_bytes()
    i = meta["data_offset"]
    assert raw[i - 2:i] == bytes([12, 8])
    word = int.from_bytes(raw[i + 4:i + 8], "little")
    assert (word & 0x3FFF, (word >> 14) & 0x3FFF, word >> 28) == (1, 2, 1)


def test_dat_tail_type_and_size(tmp_path):
    p = tmp_path / "a.dat"
    write_events(p, E[:2])
    p.write_bytes(p.read_bytes() + b"\x01\x02\x03")
    got, meta = read_events(p)
    assert len(got) == 2 and meta["anomalies"]["truncated_tail_bytes"] == 3
    assert np.array_equal(iter_events(p, chunk_events=16).read_all(), got)
    q = tmp_path / "b.dat"
    q.write_bytes(b"% Version 2\n" + bytes([14, 8]) + bytes(16))
    with pytest.raises(UnsupportedFormatError) as e:
        read_events(q)
    assert e.value.offset == 12
    q.write_bytes(b"% Version 2\n" + bytes([12, 4]))
    with pytest.raises(CorruptFileError):
        read_events(q)
    q.write_bytes(b"% Version 2\n")
    with pytest.raises(TruncatedFileError):
        read_events(q)


def test_dat_writer_refuses_what_it_cannot_hold(tmp_path):
    with pytest.raises(EventValueError):
        write_events(tmp_path / "a.dat", ev([(0, 0, 1 << 33, 0)]))
    with pytest.raises(EventValueError):
        write_events(tmp_path / "a.dat", ev([(0, 0, 0, 0), (0, 0, 1 << 31, 0)]))


# --- NPY ----------------------------------------------------------------------------------
def test_npy_round_trip_and_foreign(tmp_path):
    p = tmp_path / "a.npy"
    write_events(p, E)
    got, meta = read_events(p)
    assert np.array_equal(got, E) and meta["format"] == "npy"
    a = np.zeros(3, dtype=[("x", "<u2"), ("y", "<u2"), ("p", "?"), ("t", "<i8"), ("z", "f4")])
    a["x"], a["t"], a["p"] = [1, 2, 3], [7, 8, 9], [True, False, True]
    q = tmp_path / "b.npy"
    np.save(q, a)
    got = np.concatenate(list(iter_events(q, chunk_events=16)))
    assert list(got["p"]) == [1, 0, 1] and list(got["t"]) == [7, 8, 9]


def test_npy_errors(tmp_path):
    p = tmp_path / "a.npy"
    write_events(p, E)
    raw = p.read_bytes()
    p.write_bytes(raw[:-5])
    with pytest.raises(TruncatedFileError) as e:
        read_events(p)
    hdr = len(raw) - 3 * 13
    assert e.value.offset == hdr + 2 * 13
    np.save(p, np.zeros(3))
    with pytest.raises(UnsupportedFormatError):
        read_events(p)
    np.save(p, np.zeros((2, 2), dtype=EVENT_DTYPE))
    with pytest.raises(UnsupportedFormatError):
        read_events(p)
    a = np.zeros(2, dtype=[("x", "<i4"), ("y", "<u2"), ("t", "<i8"), ("p", "i1")])
    a["x"][1] = 70000
    np.save(p, a)
    with pytest.raises(CorruptFileError) as e:
        read_events(p)
    assert e.value.offset == p.stat().st_size - a.dtype.itemsize


# --- CSV ----------------------------------------------------------------------------------
def test_csv_round_trip_and_column_order(tmp_path):
    p = tmp_path / "a.csv"
    write_events(p, E)
    assert p.read_text().splitlines()[0] == "x,y,t,p"
    got, _ = read_events(p)
    assert np.array_equal(got, E)
    q = tmp_path / "b.csv"
    q.write_bytes(b"# comment\nt, X ,p,y,extra\r\n5,1,-1,2,9\r\n\r\n6,3,1,4,9\n")
    got, meta = read_events(q)
    assert np.array_equal(got, ev([(1, 2, 5, 0), (3, 4, 6, 1)]))
    assert meta["data_offset"] == len(b"# comment\nt, X ,p,y,extra\r\n")


@pytest.mark.parametrize("bad", [b"1,2,3\n", b"1,2,x,0\n", b"1,70000,3,0\n", b"1,2,3,2\n",
                                 b"1.5,2,3,0\n", b"1,2,99999999999999999999,0\n"])
def test_csv_bad_line_offset(tmp_path, bad):
    head = b"x,y,t,p\n1,1,1,1\n"
    p = tmp_path / "a.csv"
    p.write_bytes(head + bad + b"5,5,5,0\n")
    with pytest.raises(CorruptFileError) as e:
        read_events(p)
    assert e.value.offset == len(head)
    with pytest.raises(CorruptFileError):
        iter_events(p, chunk_events=16).read_all()


def test_csv_header_errors(tmp_path):
    p = tmp_path / "a.csv"
    p.write_bytes(b"a,b,c\n1,2,3\n")
    with pytest.raises(CorruptFileError):
        read_events(p)
    p.write_bytes(b"")
    with pytest.raises(EventFileError):
        read_events(p)


# --- detection ----------------------------------------------------------------------------
def test_detection(tmp_path, sparklers, dvx):
    assert detect_format(sparklers) == "evt2"
    assert detect_format(dvx) == "aedat4"
    cases = {
        "a.raw": (b"% evt 2.1\n% end\n", UnsupportedFormatError),
        "b.raw": (b"% date x\n% end\n\x00\x00", UnsupportedFormatError),
        "c.raw": (b"\x00\x80\x00\x00", UnsupportedFormatError),
        "d.bin": (b"\x00\x01", UnsupportedFormatError),
        "e.aedat": (b"#!AER-DAT2.0\r\n", UnsupportedFormatError),
        "f.h5": (b"\x89HDF\r\n\x1a\n" + bytes(64), UnsupportedFormatError),
    }
    for name, (data, exc) in cases.items():
        p = tmp_path / name
        p.write_bytes(data)
        with pytest.raises(exc):
            read_events(p)
    q = tmp_path / "noext"
    q.write_bytes(b"x,y,t,p\n1,2,3,1\n")
    assert detect_format(q) == "csv"
    r = tmp_path / "fmt3"
    r.write_bytes(b"% format EVT3;width=10;height=5\n% end\n")
    assert detect_format(r) == "evt3"
    s = tmp_path / "c.raw"
    got, meta = read_events(s, fmt="evt3")  # header-less RAW read by naming the format
    assert len(got) == 0 and meta["format"] == "evt3"
    with pytest.raises(EventFileError):
        read_events(tmp_path / "missing.raw")
    with pytest.raises(ValueError):
        write_events(tmp_path / "x.bin", E)
