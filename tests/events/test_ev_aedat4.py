"""AEDAT 4 framing: truncation and corruption are reported at packet offsets."""

import struct

import pytest

from npulse.host.events import CorruptFileError, TruncatedFileError, UnsupportedFormatError, \
    read_events
from npulse.host.events.aedat4 import _walk


def test_truncated_last_packet_is_counted(tmp_path, dvx):
    data = dvx.read_bytes()
    packets, start, tail, _ = _walk(str(dvx))
    off, sid, size = packets[50]
    p = tmp_path / "t.aedat4"
    p.write_bytes(data[: off + 8 + size // 2])
    ev, meta = read_events(p)
    assert meta["anomalies"]["truncated_tail_bytes"] == 8 + size // 2
    assert meta["first_anomaly_offset"] == off
    full, _ = read_events(dvx)
    assert len(ev) < len(full) and (ev == full[: len(ev)]).all()


def test_corrupt_packet_names_its_offset(tmp_path, dvx):
    data = bytearray(dvx.read_bytes())
    packets, *_ = _walk(str(dvx))
    off, sid, size = packets[10]
    data[off + 8: off + 8 + size] = bytes(size)  # zeroed payload: LZ4 fails
    p = tmp_path / "c.aedat4"
    p.write_bytes(bytes(data))
    with pytest.raises(CorruptFileError) as e:
        read_events(p)
    assert e.value.offset == off


def test_undeclared_stream_and_header_errors(tmp_path, dvx):
    data = bytearray(dvx.read_bytes())
    packets, *_ = _walk(str(dvx))
    off = packets[3][0]
    struct.pack_into("<i", data, off, 77)
    p = tmp_path / "s.aedat4"
    p.write_bytes(bytes(data))
    with pytest.raises(CorruptFileError) as e:
        read_events(p)
    assert e.value.offset == off
    p.write_bytes(bytes(data[:16]))
    with pytest.raises(TruncatedFileError):
        read_events(p)
    p.write_bytes(b"#!AER-DAT3.1\r\n")
    with pytest.raises(UnsupportedFormatError):
        read_events(p)
