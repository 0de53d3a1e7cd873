"""Onboard autopilot logs as bridge sources: ArduPilot DataFlash (``.BIN``) and PX4 ULog (``.ulg``).

``sniff(path)`` tells a log's kind from its bytes (never from its name): ``"ulog"`` (the magic
``ULog\\x01\\x12\\x35``), ``"dataflash"`` (a first record ``0xA3 0x95 0x80``: the FMT of FMT),
``"mavlink"`` (a telemetry log: MAVLink frames with good CRCs in its first 64 KiB: 1 for a file up
to 4 KiB, 3 for a longer one), else LogFormatError naming what it is not. An empty file is refused.

Readings get the sensor and axis names of the tlog path (``host/telemetry.py``), in SI units:

| sensor (x, y, z) | DataFlash (pymavlink's DFReader) | ULog (pyulog) |
|---|---|---|
| attitude, rad | ATT Roll, Pitch, Yaw (deg) | vehicle_attitude q -> roll, pitch, yaw |
| gyroscope, rad/s | IMU GyrX, GyrY, GyrZ | sensor_combined gyro_rad[0..2] |
| accelerometer, m/s^2 | IMU AccX, AccY, AccZ | sensor_combined accelerometer_m_s2[0..2] |
| magnetometer, uT | MAG MagX, MagY, MagZ (mGauss x 0.1) | vehicle_magnetometer magnetometer_ga[0..2] (G x 100) |
| battery V, A, % | BAT Volt, Curr, RemPct | battery_status voltage_v, current_a, remaining x 100 |
| altitude m, m, m/s | BARO Alt (relative), GPS Alt (MSL), -GPS VZ | -vehicle_local_position z, vehicle_gps_position alt (mm), -vehicle_local_position vz |

Only instance 0 of a sensor is read (IMU/MAG/BARO/GPS ``I``, BAT ``Inst``; ULog ``multi_id`` 0), so
two IMUs are not interleaved. Stream time is the log's own clock: DataFlash ``TimeUS``, ULog
``timestamp`` (µs since boot), in seconds. An onboard log is written by the vehicle itself, so it
has no HEARTBEAT: one ``Heartbeat`` per second of log time while records keep coming stands for it
(a gap in the log then reads as a lost link, as it would live). Records whose value is not finite
are counted in ``stats['nonfinite']`` by the bridge's source; a PX4 "unknown" (remaining < 0,
current < 0) is skipped like MAVLink's -1.
"""

from __future__ import annotations

import contextlib
import heapq
import io
import math
import re
from pathlib import Path
from typing import Iterator

from npulse.host.telemetry import Reading

from .errors import BridgeError
from .pacing import ReplayPacer
from .schedule import Heartbeat

ULOG_MAGIC = b"ULog\x01\x12\x35"
DF_MAGIC = b"\xa3\x95\x80"
SNIFF_BYTES = 65536


class LogFormatError(BridgeError):
    """A log file of no kind the bridge reads (or one that its reader rejects)."""


def sniff(path: str | Path) -> str:
    """``"ulog"``, ``"dataflash"`` or ``"mavlink"``; LogFormatError for anything else."""
    p = Path(path)
    try:
        with open(p, "rb") as f:
            head = f.read(SNIFF_BYTES)
        size = p.stat().st_size
    except OSError as exc:
        raise LogFormatError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if not head:
        raise LogFormatError(f"{path}: empty log file")
    if head.startswith(ULOG_MAGIC):
        return "ulog"
    if head.startswith(DF_MAGIC):
        return "dataflash"
    good = _mavlink_frames(head)
    if good >= (1 if size <= 4096 else 3):
        return "mavlink"
    raise LogFormatError(f"{path}: not a log the bridge reads: no MAVLink telemetry (.tlog: {good} good frames in "
                         f"the first {len(head):,} bytes), not an ArduPilot dataflash log (.BIN: starts "
                         f"A3 95 80), not a PX4 ULog (.ulg: starts 'ULog')")


def _mavlink_frames(data: bytes) -> int:
    from pymavlink.dialects.v20 import ardupilotmega as mav

    m = mav.MAVLink(None)
    m.robust_parsing = True
    try:
        msgs = m.parse_buffer(data) or []
    except Exception:  # pymavlink raises its own MAVError on some garbage even when robust
        return 0
    return sum(1 for x in msgs if x.get_type() != "BAD_DATA" and not x.get_type().startswith("UNKNOWN"))


# -- DataFlash -----------------------------------------------------------------------------------

# (message, instance field, [(field, sensor, axis, scale)])
DF_FIELDS = (
    ("ATT", None, [("Roll", "attitude", "x", math.pi / 180), ("Pitch", "attitude", "y", math.pi / 180),
                   ("Yaw", "attitude", "z", math.pi / 180)]),
    ("IMU", "I", [("GyrX", "gyroscope", "x", 1.0), ("GyrY", "gyroscope", "y", 1.0), ("GyrZ", "gyroscope", "z", 1.0),
                  ("AccX", "accelerometer", "x", 1.0), ("AccY", "accelerometer", "y", 1.0),
                  ("AccZ", "accelerometer", "z", 1.0)]),
    ("MAG", "I", [("MagX", "magnetometer", "x", 0.1), ("MagY", "magnetometer", "y", 0.1),
                  ("MagZ", "magnetometer", "z", 0.1)]),
    ("BAT", "Inst", [("Volt", "battery", "x", 1.0), ("Curr", "battery", "y", 1.0), ("RemPct", "battery", "z", 1.0)]),
    ("BARO", "I", [("Alt", "altitude", "x", 1.0)]),
    ("GPS", "I", [("Alt", "altitude", "y", 1.0), ("VZ", "altitude", "z", -1.0)]),
)
DF_TYPES = tuple(m for m, _, _ in DF_FIELDS)


class _Skipped(io.StringIO):
    """Collects DFReader's own prints ("bad header 0x.. at OFFSET": one skipped byte each)."""

    def __init__(self, counters: dict):
        super().__init__()
        self.counters = counters

    def write(self, s: str) -> int:
        for line in s.splitlines():
            m = re.match(r"bad header 0x[0-9a-f]+ 0x[0-9a-f]+ at (\d+)|bad header 0x[0-9a-f]+ at (\d+)", line)
            if m:
                self.counters["bad"] = self.counters.get("bad", 0) + 1
                off = int(m.group(1) or m.group(2))
                if self.counters.get("first_bad_offset") is None:
                    self.counters["first_bad_offset"] = off
        return len(s)


@contextlib.contextmanager
def _fd_captured(sink):
    """Capture what C code writes to fd 2 (pymavlink's dfindexer prints every skipped byte while it
    indexes) into ``sink``."""
    import os
    import sys
    import tempfile

    try:
        sys.stderr.flush()
    except Exception:  # pragma: no cover
        pass
    saved = os.dup(2)
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            sink.write(tmp.read().decode("utf-8", "replace"))


def dataflash_readings(path: str | Path, counters: dict | None = None) -> Iterator[Reading]:
    """Readings of an ArduPilot DataFlash log, in file order (pymavlink's DFReader). Bytes DFReader
    skips (no record header there) are counted in ``counters['bad']`` (``first_bad_offset``), not
    printed."""
    from pymavlink import DFReader

    counters = {} if counters is None else counters
    sink = _Skipped(counters)
    try:
        with _fd_captured(sink), contextlib.redirect_stderr(sink), contextlib.redirect_stdout(sink):
            log = DFReader.DFReader_binary(str(path), zero_time_base=True)
    except Exception as exc:  # DFReader raises plain Exceptions and struct errors on garbage
        raise LogFormatError(f"{path}: not a readable dataflash log: {exc}") from None
    table = {m: (inst, rows) for m, inst, rows in DF_FIELDS}
    while True:
        try:
            with contextlib.redirect_stderr(sink), contextlib.redirect_stdout(sink):
                msg = log.recv_match(type=list(DF_TYPES))
        except Exception as exc:
            raise LogFormatError(f"{path}: dataflash record at byte {getattr(log, 'offset', '?')}: {exc}") from None
        if msg is None:
            return
        inst, rows = table[msg.get_type()]
        if inst is not None and int(getattr(msg, inst, 0) or 0) != 0:
            continue
        us = getattr(msg, "TimeUS", None)
        t = us / 1e6 if us is not None else float(getattr(msg, "_timestamp", 0.0) or 0.0)
        for field, sensor, axis, scale in rows:
            raw = getattr(msg, field, None)
            if raw is None:
                continue
            yield Reading(t, msg.get_type(), sensor, axis, float(raw) * scale)


# -- ULog ----------------------------------------------------------------------------------------

def _euler(q0: float, q1: float, q2: float, q3: float) -> tuple[float, float, float]:
    """Roll, pitch, yaw (rad) of a unit quaternion (w, x, y, z), ZYX convention as PX4 uses."""
    roll = math.atan2(2 * (q0 * q1 + q2 * q3), 1 - 2 * (q1 * q1 + q2 * q2))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (q0 * q2 - q3 * q1))))
    yaw = math.atan2(2 * (q0 * q3 + q1 * q2), 1 - 2 * (q2 * q2 + q3 * q3))
    return roll, pitch, yaw


# topic -> [(field, sensor, axis, scale, skip_negative)]
ULOG_FIELDS = {
    "sensor_combined": [(f"gyro_rad[{i}]", "gyroscope", a, 1.0, False) for i, a in enumerate("xyz")]
    + [(f"accelerometer_m_s2[{i}]", "accelerometer", a, 1.0, False) for i, a in enumerate("xyz")],
    "vehicle_magnetometer": [(f"magnetometer_ga[{i}]", "magnetometer", a, 100.0, False) for i, a in enumerate("xyz")],
    "battery_status": [("voltage_v", "battery", "x", 1.0, True), ("current_a", "battery", "y", 1.0, True),
                       ("remaining", "battery", "z", 100.0, True)],
    "vehicle_local_position": [("z", "altitude", "x", -1.0, False), ("vz", "altitude", "z", -1.0, False)],
    "vehicle_gps_position": [("alt", "altitude", "y", 1e-3, False), ("altitude_msl_m", "altitude", "y", 1.0, False)],
}
ULOG_TOPICS = ("vehicle_attitude", *ULOG_FIELDS)


def ulog_readings(path: str | Path, counters: dict | None = None) -> Iterator[Reading]:
    """Readings of a PX4 ULog, in time order (pyulog). pyulog's own complaints about a corrupt file
    (it reads on past them) are counted in ``counters['bad']``, not printed; a topic without a
    ``timestamp`` field is skipped and counted in ``counters['bad_topics']``."""
    from npulse.host.extras import require

    pyulog = require("pyulog", "reading a PX4 ULog (.ulg)")
    counters = {} if counters is None else counters
    sink = io.StringIO()
    try:
        with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
            log = pyulog.ULog(str(path), list(ULOG_TOPICS))
    except Exception as exc:  # pyulog raises many kinds on a corrupt file
        raise LogFormatError(f"{path}: not a readable ULog: {exc}") from None
    counters["bad"] = counters.get("bad", 0) + sum(1 for line in sink.getvalue().splitlines()
                                                   if "corrupt" in line.lower() or "error" in line.lower())
    streams = []
    for ds in log.data_list:
        if ds.multi_id != 0 or ds.name not in ULOG_TOPICS:
            continue
        if "timestamp" not in ds.data:
            counters["bad_topics"] = counters.get("bad_topics", 0) + 1
            continue
        streams.append(_topic_readings(ds))
    yield from heapq.merge(*streams, key=lambda r: r.time_s)


def _topic_readings(ds) -> Iterator[Reading]:
    d = ds.data
    ts = d["timestamp"]
    if ds.name == "vehicle_attitude":
        q = [d.get(f"q[{i}]") for i in range(4)]
        if any(c is None for c in q):
            return
        for k in range(len(ts)):
            for axis, v in zip("xyz", _euler(*(float(c[k]) for c in q))):
                yield Reading(float(ts[k]) / 1e6, ds.name, "attitude", axis, v)
        return
    rows = [r for r in ULOG_FIELDS[ds.name] if r[0] in d]
    if ds.name == "vehicle_gps_position" and any(r[0] == "altitude_msl_m" for r in rows):
        rows = [r for r in rows if r[0] != "alt"]  # newer PX4: altitude_msl_m (m) replaces alt (mm)
    for k in range(len(ts)):
        for field, sensor, axis, scale, skip_negative in rows:
            raw = float(d[field][k])
            if skip_negative and raw < 0:
                continue  # PX4's "unknown"
            yield Reading(float(ts[k]) / 1e6, ds.name, sensor, axis, raw * scale)


# -- the items a source yields -------------------------------------------------------------------

def log_items(path: str | Path, kind: str, counters: dict | None = None) -> Iterator[Reading | Heartbeat]:
    """Readings of a dataflash or ULog file, with one Heartbeat per second of log time (see above)."""
    gen = dataflash_readings(path, counters) if kind == "dataflash" else ulog_readings(path, counters)
    next_hb = None
    for r in gen:
        if next_hb is None or r.time_s >= next_hb:
            yield Heartbeat(r.time_s)
            next_hb = math.floor(r.time_s) + 1.0
        yield r


class AutopilotLogSource:
    """A dataflash or ULog file as a bridge source, with ``MavlinkSource``'s interface (``poll``,
    ``eof``, ``replay``, ``stats``, ``receive_errors``, ``close``). Replayed at the log's own pace
    (scaled by ``speed``), or at once with ``fast``. ``stats['messages']`` counts the readings'
    records (one per reading here: a log has no frames to lose), ``stats['kind']`` the log kind."""

    BATCH = 500

    def __init__(self, path: str, kind: str, fast: bool = False, speed: float = 1.0, clock=None):
        import time

        self.path, self.kind = path, kind
        self.replay, self.fast, self.speed = True, fast, speed
        self.clock = clock or time.monotonic
        self.eof = False
        self._counters: dict = {}
        self._items = log_items(path, kind, self._counters)
        self._held = None
        self.pacer = ReplayPacer(speed, self.clock)
        self.last_time: float | None = None
        self.stats = {"kind": kind, "messages": 0, "bad": 0, "mapped": 0, "readings": 0, "heartbeats": 0,
                      "other_heartbeats": 0, "nonfinite": 0, "bad_time": 0}

    @property
    def receive_errors(self) -> int:
        return 0

    def poll(self, timeout: float = 0.05) -> list:
        out: list = []
        if self.eof:
            return out
        deadline = self.clock() + timeout
        for _ in range(self.BATCH):
            item = self._held if self._held is not None else next(self._items, None)
            self._held = None
            if item is None:
                self.eof = True
                self.stats["bad"] = self._counters.get("bad", 0)
                if self._counters.get("first_bad_offset") is not None:
                    self.stats["first_bad_offset"] = self._counters["first_bad_offset"]
                break
            if not self.fast:
                if not self.pacer.wait(item.time_s, deadline):
                    self._held = item
                    break
            out += self._convert(item)
        return out

    def _convert(self, item) -> list:
        self.stats["bad"] = self._counters.get("bad", 0)
        self.last_time = item.time_s if self.last_time is None else max(self.last_time, item.time_s)
        if isinstance(item, Heartbeat):
            self.stats["heartbeats"] += 1
            return [item]
        self.stats["messages"] += 1
        self.stats["mapped"] += 1
        if not math.isfinite(item.value):
            self.stats["nonfinite"] += 1
            return []
        self.stats["readings"] += 1
        return [item]

    def close(self) -> None:
        close = getattr(self._items, "close", None)
        if close is not None:
            close()
