"""The real MAVLink logs through the firmware's MAVLink input (native build of src/telemetry.*,
src/mavlink_rx.*: `make firmware-mavlink-replay`), counted against pymavlink on the same bytes.

The .tlog's 8-byte timestamps are stripped by walking its records (timestamp, then one frame whose
length its header gives), so both parsers see the byte stream the UART would carry. pymavlink
parses with the ardupilotmega dialect (a superset of common: every message id in the logs).
Issue 15: all 9,469 frames of the messages the firmware uses parse (the old 64-byte parser lost
533); valid frames of other messages count as "unknown", never as "bad CRC" (the old one counted
25,943 bad CRCs); the lock is the autopilot (1, 1) and only its 263 heartbeats count.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from collections import Counter
from pathlib import Path

import pytest

import fwsim
from fwsim import ROOT

apm = pytest.importorskip("pymavlink.dialects.v20.ardupilotmega", reason="pymavlink not installed")

pytestmark = pytest.mark.skipif(shutil.which("g++") is None or shutil.which("make") is None,
                                reason="g++ or make not found: the replay tool is a native build")

REPLAY = ROOT / "build" / "firmware-native" / "mavlink_replay"
USED = {"HEARTBEAT": 0, "SYS_STATUS": 1, "SCALED_IMU": 26, "RAW_IMU": 27, "ATTITUDE": 30,
        "GLOBAL_POSITION_INT": 33, "SCALED_IMU2": 116, "BATTERY_STATUS": 147}
LOG_DIRS = [ROOT / "tests" / "data" / "mavlink", ROOT.parent / "shared" / "data" / "mavlink"]
LOGS = [p for d in LOG_DIRS if d.is_dir() for p in sorted(d.glob("*.tlog"))]


@pytest.fixture(scope="module", autouse=True)
def built():
    fwsim.make("firmware-mavlink-replay")


def strip_tlog(data: bytes) -> bytes:
    """The frames of a .tlog without its timestamps; from the first record that is not a frame
    on, the rest is kept as it is (trailing junk goes to both parsers alike)."""
    out, i = bytearray(), 0
    while i + 9 < len(data):
        j = i + 8
        if data[j] == 0xFD:
            n = 12 + data[j + 1] + (13 if data[j + 2] & 1 else 0)
        elif data[j] == 0xFE:
            n = 8 + data[j + 1]
        else:
            break
        if j + n > len(data):
            break
        out += data[j:j + n]
        i = j + n
    return bytes(out) + data[i:]


def pymavlink_counts(raw: bytes) -> tuple[Counter, int, list]:
    mav = apm.MAVLink(None)
    mav.robust_parsing = True
    good, bad, msgs = Counter(), 0, []
    for k in range(0, len(raw), 4096):
        for m in mav.parse_buffer(raw[k:k + 4096]) or []:
            if m.get_type() == "BAD_DATA":
                bad += 1
                continue
            good[m.get_msgId()] += 1
            msgs.append(m)
    return good, bad, msgs


def expected_lock(msgs: list) -> tuple[tuple[int, int] | None, int, int]:
    """The firmware's source rule (firmware/README.md "MAVLink input") applied to pymavlink's
    messages: lock onto the first HEARTBEAT with autopilot != INVALID (8) and type != GCS (6); count
    the used frames from elsewhere (and before the lock) as filtered, and the lock's heartbeats."""
    lock, filtered, beats = None, 0, 0
    for m in msgs:
        if m.get_msgId() not in USED.values():
            continue
        src = (m.get_srcSystem(), m.get_srcComponent())
        if m.get_type() == "HEARTBEAT":
            pilot = m.autopilot != 8 and m.type != 6
            if lock is None and pilot:
                lock = src
            if src == lock:
                beats += pilot
            elif pilot:
                filtered += 1
        elif src != lock:
            filtered += 1
    return lock, filtered, beats


def replay(tmp_path: Path, raw: bytes, chunk: int = 64) -> dict:
    f = tmp_path / "stream.bin"
    f.write_bytes(raw)
    r = subprocess.run([str(REPLAY), str(f), str(chunk)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


@pytest.mark.parametrize("log", LOGS, ids=lambda p: f"{p.parent.parent.parent.name}/{p.name}")
def test_real_log_frames_match_pymavlink(tmp_path, log):
    raw = strip_tlog(log.read_bytes())
    good, bad, msgs = pymavlink_counts(raw)
    got = replay(tmp_path, raw)
    ok = {int(k): v for k, v in got["ok"].items()}
    for name, mid in USED.items():
        assert ok.get(mid, 0) == good[mid], (name, ok.get(mid, 0), good[mid])
    used_total = sum(good[m] for m in USED.values())
    assert got["frames"] == used_total == got["histogram_frames"]
    # every other frame is "unknown": pymavlink's valid ones plus the ones it could not check
    others = sum(v for m, v in good.items() if m not in USED.values())
    assert others <= got["unknown"] <= others + bad, (got["unknown"], others, bad)
    assert got["bad_crc"] == 0
    lock, filtered, beats = expected_lock(msgs)
    assert tuple(got["locked"]) == (lock or (0, 0))
    assert got["filtered"] == filtered
    assert got["heartbeats"] == beats
    if log.name == "ardusub_rov_real.tlog":  # the numbers of issue 15
        assert used_total == 9469 and got["unknown"] == 35916 - 9469
        assert beats == 263 and lock == (1, 1)
        v = got["values"]
        assert v["remaining"] is None  # battery_remaining -1 in every message: unknown, not 0 %
        assert abs(v["voltage"] - 16.22) < 1e-3 and abs(v["current"] - 0.42) < 1e-6
        # the IMU group follows RAW_IMU; the interleaved SCALED_IMU2 (no second IMU: accel 0) is ignored
        raw_imu = [m for m in msgs if m.get_type() == "RAW_IMU"]
        assert any(m.get_type() == "SCALED_IMU2" and m.zacc == 0 for m in msgs)
        assert abs(v["zacc"] - raw_imu[-1].zacc * 9.80665e-3) < 1e-4, (v["zacc"], raw_imu[-1].zacc)
    if log.name == "battery_status_single.tlog":
        assert ok.get(147) == 1


@pytest.mark.parametrize("chunk", [1, 7, 4096])
def test_real_log_independent_of_read_chunks(tmp_path, chunk):
    log = ROOT / "tests" / "data" / "mavlink" / "ardusub_rov_real.tlog"
    raw = strip_tlog(log.read_bytes())
    got = replay(tmp_path, raw, chunk)
    assert got["frames"] == 9469 and got["unknown"] == 35916 - 9469 and got["bad_crc"] == 0


def test_corrupted_real_log_counts_bad_crc_and_resyncs(tmp_path):
    """Flip one payload byte in every 50th frame of a used message: exactly those become bad CRC,
    every other frame still parses (a bad frame is skipped by its length, nothing rescanned)."""
    log = ROOT / "tests" / "data" / "mavlink" / "ardusub_rov_real.tlog"
    raw = bytearray(strip_tlog(log.read_bytes()))
    i, k, flipped = 0, 0, 0
    while i < len(raw):
        n = 12 + raw[i + 1] + (13 if raw[i + 2] & 1 else 0)
        mid = raw[i + 7] | raw[i + 8] << 8 | raw[i + 9] << 16
        if mid in USED.values() and raw[i + 1] > 0:
            k += 1
            if k % 50 == 0:
                raw[i + 10] ^= 0x01
                flipped += 1
        i += n
    got = replay(tmp_path, bytes(raw))
    assert got["bad_crc"] == flipped > 100
    assert got["frames"] == 9469 - flipped
    assert got["unknown"] == 35916 - 9469


def _frames_strategy():
    from hypothesis import strategies as st

    mav = apm.MAVLink(None, srcSystem=1, srcComponent=1)
    mav.robust_parsing = True

    def known(t):
        kind, v = t
        if kind == 0:
            m = mav.attitude_encode(1, v, -v, v / 2, 0, 0, 0)
        elif kind == 1:
            m = mav.sys_status_encode(0, 0, 0, 0, 12000, -1, -1, 0, 0, 0, 0, 0, 0)
        else:
            m = mav.heartbeat_encode(2, 3, 0, 0, 4)
        return ("ok", bytes(m.pack(mav)))

    def unknown(t):
        n, fill = t  # GPS_RAW_INT-like id 24 (not in the dialect) with any payload length
        hdr = bytes([0xFD, n, 0, 0, 0, 1, 1, 24, 0, 0])
        return ("unknown", hdr + bytes([fill]) * n + b"\x12\x34")

    def bad(t):
        _, b = known(t)
        b = bytearray(b)
        b[-1] ^= 0xFF
        return ("bad_crc", bytes(b))

    nostart = st.integers(0, 255).filter(lambda x: x not in (0xFD, 0xFE))
    garbage = st.lists(nostart, min_size=1, max_size=30).map(lambda x: ("garbage", bytes(x)))
    kt = st.tuples(st.integers(0, 2), st.floats(-3, 3, allow_nan=False))
    item = st.one_of(kt.map(known), st.tuples(st.integers(0, 255), st.integers(0, 255)).map(unknown),
                     kt.map(bad), garbage)
    return st.lists(item, min_size=1, max_size=40)


def test_fuzz_mixed_stream_counts_exactly(tmp_path):
    """hypothesis: known frames, unknown frames of any length (0..255, their payload full of 0xFD
    or anything), bad-CRC frames and garbage without start bytes, in any order: every item is
    counted in its own counter, none swallows the next one."""
    from hypothesis import given, settings, HealthCheck

    @settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
    @given(_frames_strategy())
    def check(items):
        raw = b"".join(b for _, b in items)
        got = replay(tmp_path, raw, 5)
        want = Counter()
        for kind, b in items:
            want[kind] += len(b) if kind == "garbage" else 1
        assert got["histogram_frames"] == want["ok"]
        assert got["histogram_unknown"] == want["unknown"]
        assert got["histogram_bad_crc"] == want["bad_crc"]
        assert got["histogram_garbage"] == want["garbage"]
        assert (got["frames"], got["unknown"], got["bad_crc"], got["garbage"]) == (
            want["ok"], want["unknown"], want["bad_crc"], want["garbage"])

    check()
