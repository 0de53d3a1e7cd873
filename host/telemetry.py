"""Which MAVLink fields become which npulse sensor channel, and their conversion to SI units.

Each row: (message type, field, sensor name, axis, scale) with value_SI = raw * scale. Units follow
the MAVLink common dialect: ATTITUDE rad; SCALED_IMU*/RAW_IMU mG, mrad/s, mgauss (ArduPilot sends
RAW_IMU in the same units); SYS_STATUS mV, cA, %; BATTERY_STATUS mV, cA, %;
GLOBAL_POSITION_INT mm, cm/s. BATTERY_STATUS as the firmware reads it (firmware/README.md "MAVLink
input"): only battery id 0; its voltage is the sum of the ``voltages`` cells that are not UINT16_MAX
plus the ``voltages_ext`` cells that are neither 0 (not supported) nor UINT16_MAX (autopilots send
either the pack in cell 0 or one value per cell); the row order of ``FIELDS`` is the bridge's
preference among fresh sources (host/bridge/schedule.py), BATTERY_STATUS before SYS_STATUS as in
the firmware.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

G0 = 9.80665


@dataclass(frozen=True)
class FieldMap:
    msg: str
    field: str
    sensor: str
    axis: str
    scale: float


FIELDS: tuple[FieldMap, ...] = (
    FieldMap("ATTITUDE", "roll", "attitude", "x", 1.0),
    FieldMap("ATTITUDE", "pitch", "attitude", "y", 1.0),
    FieldMap("ATTITUDE", "yaw", "attitude", "z", 1.0),
    *(FieldMap(m, f"{a}gyro", "gyroscope", a, 1e-3) for m in ("SCALED_IMU", "RAW_IMU", "SCALED_IMU2") for a in "xyz"),
    *(FieldMap(m, f"{a}acc", "accelerometer", a, G0 * 1e-3) for m in ("SCALED_IMU", "RAW_IMU", "SCALED_IMU2") for a in "xyz"),
    *(FieldMap(m, f"{a}mag", "magnetometer", a, 0.1) for m in ("SCALED_IMU", "RAW_IMU", "SCALED_IMU2") for a in "xyz"),
    FieldMap("BATTERY_STATUS", "voltages", "battery", "x", 1e-3),
    FieldMap("BATTERY_STATUS", "current_battery", "battery", "y", 1e-2),
    FieldMap("BATTERY_STATUS", "battery_remaining", "battery", "z", 1.0),
    FieldMap("SYS_STATUS", "voltage_battery", "battery", "x", 1e-3),
    FieldMap("SYS_STATUS", "current_battery", "battery", "y", 1e-2),
    FieldMap("SYS_STATUS", "battery_remaining", "battery", "z", 1.0),
    FieldMap("GLOBAL_POSITION_INT", "relative_alt", "altitude", "x", 1e-3),
    FieldMap("GLOBAL_POSITION_INT", "alt", "altitude", "y", 1e-3),
    FieldMap("GLOBAL_POSITION_INT", "vz", "altitude", "z", -1e-2),
)
MESSAGE_TYPES = tuple(sorted({f.msg for f in FIELDS}))


@dataclass(frozen=True)
class Reading:
    time_s: float
    msg: str
    sensor: str
    axis: str
    value: float


def _unknown(f: FieldMap, raw) -> bool:
    """The MAVLink "unknown" sentinels of the mapped fields (common.xml ``invalid``): SYS_STATUS
    voltage_battery UINT16_MAX, current_battery -1, battery_remaining -1; BATTERY_STATUS every cell
    UINT16_MAX (``_pack_mv`` gives None), current_battery -1, battery_remaining -1. The firmware applies the same
    (src/telemetry.h)."""
    if f.field == "voltage_battery":
        return raw in (0xFFFF, -1)
    if f.field in ("current_battery", "battery_remaining"):
        return raw == -1
    return False


def _pack_mv(cells, ext) -> int | None:
    """BATTERY_STATUS pack voltage (mV): the cells that are not UINT16_MAX summed, plus the
    ``voltages_ext`` cells that are not 0 or UINT16_MAX; None when no cell is known."""
    known = [int(c) for c in (cells or ()) if int(c) != 0xFFFF]
    if not known:
        return None
    return sum(known) + sum(int(c) for c in (ext or ()) if int(c) not in (0, 0xFFFF))


def readings(msg) -> Iterator[Reading]:
    """SI readings of one pymavlink message (nothing for types we do not map or unset fields)."""
    mtype = msg.get_type()
    if mtype == "BATTERY_STATUS" and getattr(msg, "id", 0) != 0:
        return  # another battery's status: the firmware reads battery 0 only
    t = float(getattr(msg, "_timestamp", 0.0) or 0.0)
    for f in FIELDS:
        if f.msg != mtype:
            continue
        raw = getattr(msg, f.field, None)
        if f.field == "voltages":
            raw = _pack_mv(raw, getattr(msg, "voltages_ext", None))
        if raw is None:
            continue
        if _unknown(f, raw):
            continue  # the field's MAVLink "unknown" sentinel: no reading (SPEC Sect. 3)
        yield Reading(t, mtype, f.sensor, f.axis, float(raw) * f.scale)


def tlog_readings(path: str | Path, limit: int | None = None) -> Iterator[Reading]:
    """Readings from a MAVLink telemetry log (.tlog), in file order. Unparseable frames are skipped
    by pymavlink and counted in its ``mav_count``/bad-data statistics."""
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(str(path), robust_parsing=True)
    n = 0
    try:
        while True:
            msg = conn.recv_match(type=list(MESSAGE_TYPES), blocking=False)
            if msg is None:
                break
            for r in readings(msg):
                yield r
                n += 1
                if limit is not None and n >= limit:
                    return
    finally:
        conn.close()
