"""Bad event input that used to escape the policy (issue 18): an AEDAT 4 IOHeader that made ``aedat``
abort the process, an NPY with shape (-1,), events outside the stated geometry, a forced format that
contradicts the file."""

from __future__ import annotations

import json
import struct
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from npulse.host.events import EVENT_DTYPE, iter_events, read_events
from npulse.host.events.aedat4 import _io_header
from npulse.host.events.errors import CorruptFileError, UnsupportedFormatError
from npulse.host.events.evt3write import write_evt3
from npulse.host.events.info import format_summary, summarize

from _evhelpers import DVX, EVT3_HEADER, TH, TL, X, Y


def _npulse(*args):
    return subprocess.run([sys.executable, "-m", "npulse", *map(str, args)], capture_output=True, text=True)


def test_aedat4_header_byte_1383_0xEF_is_an_error_not_sigabrt(tmp_path):
    data = bytearray(DVX.read_bytes())
    assert data[1383] != 0xEF
    data[1383] = 0xEF  # the reproducer of the issue: inside the XML stream description
    bad = tmp_path / "bad.aedat4"
    bad.write_bytes(bytes(data))
    proc = _npulse("info", bad)
    assert proc.returncode == 1, (proc.returncode, proc.stderr[-500:])
    assert f"npulse info: error: {bad}:byte 1383: bad AEDAT 4 IOHeader: stream description is not UTF-8" \
        in proc.stderr
    assert "panicked" not in proc.stderr
    with pytest.raises(CorruptFileError, match="byte 1383"):
        read_events(bad)
    with pytest.raises(CorruptFileError, match="byte 1383"):
        iter_events(bad)


def test_aedat4_header_checks_accept_the_real_file_and_what_they_pass_never_aborts(tmp_path):
    """Every one-byte change of the IOHeader (to 0xEF, 0x00, 0xFF) that the validation lets through
    is read by ``aedat`` in a child process without a crash (rc 0 or a typed error)."""
    data = DVX.read_bytes()
    hsize = struct.unpack_from("<I", data, 14)[0]
    header = data[18:18 + hsize]
    _io_header(header)  # the real header passes
    passed = []
    for i in range(hsize):
        for v in (0xEF, 0x00, 0xFF):
            if header[i] == v:
                continue
            h = bytearray(header)
            h[i] = v
            try:
                _io_header(bytes(h))
            except (ValueError, struct.error):
                continue
            passed.append((18 + i, v))
    assert 0 < len(passed) < 3 * hsize // 10  # most such changes are caught before aedat
    script = textwrap.dedent(f"""
        import sys
        from npulse.host.events import read_events
        from npulse.host.events.errors import EventFileError
        data = open({str(DVX)!r}, 'rb').read()
        for off, v in {passed!r}:
            m = bytearray(data); m[off] = v
            open({str(tmp_path / 'm.aedat4')!r}, 'wb').write(m)
            try:
                read_events({str(tmp_path / 'm.aedat4')!r})
            except EventFileError:
                pass
        print('done', len({passed!r}))
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          env={"RUST_BACKTRACE": "0", "PATH": "/usr/bin:/bin"})
    assert proc.returncode == 0 and "done" in proc.stdout, (proc.returncode, proc.stderr[-800:])


def test_npy_negative_count_is_an_error_everywhere(tmp_path):
    p = tmp_path / "neg.npy"
    with open(p, "wb") as f:
        np.lib.format.write_array_header_1_0(f, {"descr": np.lib.format.dtype_to_descr(EVENT_DTYPE),
                                                 "fortran_order": False, "shape": (-1,)})
        f.write(b"\0" * 26)
    with pytest.raises(CorruptFileError, match="negative record count"):
        read_events(p)
    with pytest.raises(CorruptFileError, match="negative record count"):
        iter_events(p)
    proc = _npulse("info", p)
    assert proc.returncode == 1 and "npulse info: error:" in proc.stderr and "negative record count" in proc.stderr


def _evt3_with_stray(tmp_path):
    words = [TH(0), TL(5), Y(10), X(5, 1), TL(6), Y(1037), X(850, 0), TL(7), Y(20), X(1300, 1), TL(8), Y(30), X(7, 0)]
    p = tmp_path / "stray.raw"
    p.write_bytes(EVT3_HEADER + np.array(words, dtype="<u2").tobytes())
    return p


def test_events_outside_the_stated_geometry_are_counted(tmp_path):
    p = _evt3_with_stray(tmp_path)
    ev, meta = read_events(p)
    assert meta["geometry"] == [1280, 720] and meta["geometry_source"] == "header"
    assert len(ev) == 4  # kept, by the policy
    assert meta["anomalies"]["out_of_geometry"] == 2
    assert meta["first_out_of_geometry"] == {"event": 1, "x": 850, "y": 1037}
    with iter_events(p, chunk_events=16) as s:
        s.read_all()
        assert s.meta["anomalies"]["out_of_geometry"] == 2
    summ = summarize(p)
    assert summ["anomalies"]["out_of_geometry"] == 2
    assert "out_of_geometry=2" in format_summary(summ) and "(850, 1037)" in format_summary(summ)
    out = json.loads(_npulse("info", p, "--json").stdout)
    assert out["anomalies"]["out_of_geometry"] == 2
    strict = _npulse("info", "--strict", p)
    assert strict.returncode == 1 and "out_of_geometry=2" in strict.stderr and "(850, 1037)" in strict.stderr


def test_inferred_geometry_has_no_out_of_geometry_events(tmp_path):
    p = tmp_path / "e.npy"
    ev = np.zeros(3, dtype=EVENT_DTYPE)
    ev["x"], ev["y"], ev["t"] = [1, 5000, 3], [2, 3, 4000], [1, 2, 3]
    np.save(p, ev)
    _, meta = read_events(p)
    assert meta["geometry_source"] == "inferred" and meta["anomalies"].get("out_of_geometry", 0) == 0


def test_forced_format_that_contradicts_the_file_fails_fast(tmp_path):
    ev = np.zeros(100, dtype=EVENT_DTYPE)
    ev["x"], ev["y"], ev["t"] = np.arange(100) % 640, 5, np.arange(100) * 10
    p = tmp_path / "rec.raw"
    write_evt3(p, ev)
    with pytest.raises(UnsupportedFormatError, match="says it is EVT 3.0 but the format given is 'evt2'"):
        read_events(p, fmt="evt2")
    with pytest.raises(UnsupportedFormatError, match="EVT 3.0"):
        iter_events(p, fmt="evt2")
    proc = _npulse("info", "--format", "evt2", p)
    assert proc.returncode == 1 and "npulse info: error:" in proc.stderr and "--format" in proc.stderr
    dec = _npulse("decode", p, "--codebook", "paper-90", "--format", "evt2")
    assert dec.returncode == 1 and "npulse decode: error:" in dec.stderr and "EVT 3.0" in dec.stderr
    assert len(read_events(p, fmt="evt3")[0]) == 100  # the right one still works


def test_format_hints_name_the_cli_flag(tmp_path):
    p = tmp_path / "noheader.raw"
    p.write_bytes(np.array([TH(0), TL(1)], dtype="<u2").tobytes())
    proc = _npulse("info", p)
    assert proc.returncode == 1 and "--format evt3" in proc.stderr and "npulse info: error:" in proc.stderr


def test_out_of_geometry_offset_is_the_same_whole_and_streamed(tmp_path):
    p = _evt3_with_stray(tmp_path)
    _, whole = read_events(p)
    with iter_events(p, chunk_events=16) as s:
        s.read_all()
        streamed = s.meta
    assert whole["first_anomaly_offset"] == streamed["first_anomaly_offset"] == whole["data_offset"]
    # with a reader anomaly (an unknown word) later in the file, that one's offset is the first anomaly's
    words = np.array([TH(0), TL(5), Y(1037), X(850, 0), TL(6), 0x1000, TL(7), Y(3), X(4, 1)], dtype="<u2")
    q = tmp_path / "both.raw"
    q.write_bytes(EVT3_HEADER + words.tobytes())
    _, w2 = read_events(q)
    with iter_events(q, chunk_events=16) as s:
        s.read_all()
        s2 = s.meta
    assert w2["first_anomaly_offset"] == s2["first_anomaly_offset"] == len(EVT3_HEADER) + 10
    assert w2["anomalies"]["out_of_geometry"] == s2["anomalies"]["out_of_geometry"] == 1
