"""Write the two SYNTHETIC autopilot logs of this folder, byte by byte from the formats' specs.

No real ArduPilot dataflash (.BIN) or PX4 ULog (.ulg) file is in tests/data or shared/data, and
neither pymavlink nor pyulog can write one from scratch, so these are written here:

- ``ardupilot_synthetic.BIN``: ArduPilot DataFlash binary log: every record ``0xA3 0x95 TYPE
  payload``; the FMT records (type 128: Type B, Length B, Name n, Format N, Columns Z) define ATT,
  IMU, MAG, BAT, BARO, GPS in the column layout and format letters of ArduPilot 4.x (``c`` = int16
  centi-units, ``e`` = int32 centi-units, ``L`` = int32 1e-7 degrees), then 20 s of a hovering
  copter: ATT 10 Hz, IMU 10 Hz (instances 0 and 1), MAG 5 Hz, BAT 2 Hz, BARO 5 Hz, GPS 2 Hz.
- ``px4_synthetic.ulg``: PX4 ULog version 1 (header ``ULog\\x01\\x12\\x35``, flag bits, format
  definitions, add-logged and data messages) with vehicle_attitude (q), sensor_combined,
  vehicle_magnetometer, battery_status, vehicle_gps_position, vehicle_local_position over 20 s.

They are read back by independent real readers in the tests (pymavlink's DFReader, pyulog). Re-run
``python tests/data/mavlink/make_autopilot_logs.py`` to rewrite them (deterministic).
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

HERE = Path(__file__).resolve().parent
SECONDS = 20.0

# -- ArduPilot DataFlash -------------------------------------------------------------------------

DF_STRUCT = {"a": "64s", "b": "b", "B": "B", "h": "h", "H": "H", "i": "i", "I": "I", "f": "f", "n": "4s",
             "N": "16s", "Z": "64s", "c": "h", "C": "H", "e": "i", "E": "I", "L": "i", "d": "d", "M": "b",
             "q": "q", "Q": "Q"}
DF_SCALE = {"c": 100, "C": 100, "e": 100, "E": 100, "L": 1e7}
DF_MESSAGES = {  # type id, name, format, columns (ArduPilot 4.x)
    "ATT": (1, "QccccCCCCB", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,ErrRP,ErrYaw,AEKF"),
    "IMU": (2, "QBffffffIIfBBHH", "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ,EG,EA,T,GH,AH,GHz,AHz"),
    "MAG": (3, "QBhhhhhhhhhBI", "TimeUS,I,MagX,MagY,MagZ,OfsX,OfsY,OfsZ,MOX,MOY,MOZ,Health,S"),
    "BAT": (4, "QBfffffcfB", "TimeUS,Inst,Volt,VoltR,Curr,CurrTot,EnrgTot,Temp,Res,RemPct"),
    "BARO": (5, "QBffcfIffB", "TimeUS,I,Alt,Press,Temp,CRt,SMS,Offset,GndTemp,Health"),
    "GPS": (6, "QBBIHBcLLeffffB", "TimeUS,I,Status,GMS,GWk,NSats,HDop,Lat,Lng,Alt,Spd,GCrs,VZ,Yaw,U"),
}


def _df_record(type_id: int, fmt: str, values) -> bytes:
    packed = []
    for ch, v in zip(fmt, values):
        if ch in DF_SCALE:
            v = int(round(v * DF_SCALE[ch]))
        elif ch in "nNZa":
            v = v.encode("ascii")
        packed.append(v)
    return b"\xa3\x95" + bytes([type_id]) + struct.pack("<" + "".join(DF_STRUCT[c] for c in fmt), *packed)


def _df_fmt(type_id: int, name: str, fmt: str, cols: str) -> bytes:
    length = 3 + struct.calcsize("<" + "".join(DF_STRUCT[c] for c in fmt))
    return _df_record(128, "BBnNZ", (type_id, length, name, fmt, cols))


def hover(t: float) -> dict:
    """The vehicle state at t seconds (SI units, angles in rad)."""
    return {"roll": 0.05 * math.sin(0.7 * t), "pitch": -0.03 * math.cos(0.5 * t), "yaw": 1.2 + 0.01 * t,
            "gyro": (0.035 * math.cos(0.7 * t), 0.015 * math.sin(0.5 * t), 0.01),
            "acc": (0.1 * math.sin(t), -0.05, -9.81 + 0.02 * math.cos(2 * t)),
            "mag_mgauss": (220.0 + 5 * math.sin(0.1 * t), -35.0, 410.0),
            "volt": 16.2 - 0.01 * t, "curr": 12.5 + math.sin(t), "rem": 80.0 - 0.1 * t,
            "rel_alt": 10.0 + 0.2 * math.sin(0.3 * t), "msl_alt": 112.0 + 0.2 * math.sin(0.3 * t),
            "climb": 0.06 * math.cos(0.3 * t)}


def write_bin(path: Path) -> None:
    out = bytearray(_df_fmt(128, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns"))
    for name, (tid, fmt, cols) in DF_MESSAGES.items():
        out += _df_fmt(tid, name, fmt, cols)
    rates = {"ATT": 10, "IMU": 10, "MAG": 5, "BAT": 2, "BARO": 5, "GPS": 2}
    events = sorted((k / r, name) for name, r in rates.items() for k in range(int(SECONDS * r)))
    gms0 = 302_400_000  # GPS week milliseconds
    for t, name in events:
        s = hover(t)
        us = 5_000_000 + int(round(t * 1e6))  # the log starts 5 s after boot
        tid, fmt, _ = DF_MESSAGES[name]
        deg = math.degrees
        if name == "ATT":
            vals = [(us, deg(s["roll"]), deg(s["roll"]), deg(s["pitch"]), deg(s["pitch"]), deg(s["yaw"]) % 360,
                     deg(s["yaw"]) % 360, 0.01, 0.02, 3)]
        elif name == "IMU":
            vals = [(us, i, *s["gyro"], *s["acc"], 0, 0, 45.0, 1, 1, 1000, 1000) for i in (0, 1)]
        elif name == "MAG":
            vals = [(us, 0, *(int(round(v)) for v in s["mag_mgauss"]), 0, 0, 0, 0, 0, 0, 1, us // 1000)]
        elif name == "BAT":
            vals = [(us, 0, s["volt"], s["volt"] + 0.1, s["curr"], 100.0 + t, 25.0 + t, 31.5, 0.02,
                     int(s["rem"]))]
        elif name == "BARO":
            vals = [(us, 0, s["rel_alt"], 101_200.0, 21.5, s["climb"], us // 1000, 0.0, 21.0, 1)]
        else:
            vals = [(us, 0, 3, gms0 + int(t * 1000), 2300, 14, 0.8, -35.3632621, 149.1652374, s["msl_alt"], 0.3,
                     90.0, -s["climb"], 0.0, 1)]
        for v in vals:
            out += _df_record(tid, fmt, v)
    path.write_bytes(bytes(out))


# -- PX4 ULog ------------------------------------------------------------------------------------

ULOG_TYPES = {"uint64_t": "Q", "uint32_t": "I", "int32_t": "i", "uint16_t": "H", "int16_t": "h", "uint8_t": "B",
              "int8_t": "b", "float": "f", "double": "d", "bool": "?"}
ULOG_FORMATS = {
    "vehicle_attitude": [("uint64_t", "timestamp"), ("float[4]", "q")],
    "sensor_combined": [("uint64_t", "timestamp"), ("float[3]", "gyro_rad"), ("uint32_t", "gyro_integral_dt"),
                        ("int32_t", "accelerometer_timestamp_relative"), ("float[3]", "accelerometer_m_s2"),
                        ("uint32_t", "accelerometer_integral_dt")],
    "vehicle_magnetometer": [("uint64_t", "timestamp"), ("float[3]", "magnetometer_ga")],
    "battery_status": [("uint64_t", "timestamp"), ("float", "voltage_v"), ("float", "current_a"),
                       ("float", "remaining"), ("uint8_t", "cell_count")],
    "vehicle_gps_position": [("uint64_t", "timestamp"), ("int32_t", "lat"), ("int32_t", "lon"), ("int32_t", "alt"),
                             ("float", "vel_d_m_s"), ("uint8_t", "fix_type")],
    "vehicle_local_position": [("uint64_t", "timestamp"), ("float", "x"), ("float", "y"), ("float", "z"),
                               ("float", "vz")],
}


def _ulog_msg(kind: bytes, payload: bytes) -> bytes:
    return struct.pack("<HB", len(payload), kind[0]) + payload


def _ulog_pack(fields, values) -> bytes:
    fmt = "<"
    flat = []
    for (typ, _), v in zip(fields, values):
        base, _, n = typ.partition("[")
        k = int(n[:-1]) if n else 1
        fmt += ULOG_TYPES[base] * k
        flat += list(v) if n else [v]
    return struct.pack(fmt, *flat)


def _quat(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy)


def write_ulg(path: Path) -> None:
    out = bytearray(b"ULog\x01\x12\x35" + bytes([1]) + struct.pack("<Q", 5_000_000))
    out += _ulog_msg(b"B", bytes(16) + struct.pack("<QQQ", 0, 0, 0))  # flag bits: nothing incompatible
    sys_name = b"PX4"
    out += _ulog_msg(b"I", bytes([len(b"char[3] sys_name")]) + b"char[3] sys_name" + sys_name)
    for name, fields in ULOG_FORMATS.items():
        out += _ulog_msg(b"F", f"{name}:{''.join(f'{t} {n};' for t, n in fields)}".encode())
    for msg_id, name in enumerate(ULOG_FORMATS):
        out += _ulog_msg(b"A", struct.pack("<BH", 0, msg_id) + name.encode())
    ids = {name: i for i, name in enumerate(ULOG_FORMATS)}
    rates = {"vehicle_attitude": 10, "sensor_combined": 10, "vehicle_magnetometer": 5, "battery_status": 2,
             "vehicle_gps_position": 2, "vehicle_local_position": 5}
    events = sorted((k / r, name) for name, r in rates.items() for k in range(int(SECONDS * r)))
    for t, name in events:
        s = hover(t)
        us = 5_000_000 + int(round(t * 1e6))
        if name == "vehicle_attitude":
            vals = (us, _quat(s["roll"], s["pitch"], s["yaw"]))
        elif name == "sensor_combined":
            vals = (us, s["gyro"], 4000, 0, s["acc"], 4000)
        elif name == "vehicle_magnetometer":
            vals = (us, tuple(v / 1000 for v in s["mag_mgauss"]))  # gauss
        elif name == "battery_status":
            vals = (us, s["volt"], s["curr"], s["rem"] / 100, 4)
        elif name == "vehicle_gps_position":
            vals = (us, -353632621, 1491652374, int(round(s["msl_alt"] * 1000)), -s["climb"], 3)
        else:
            vals = (us, 0.1, -0.2, -s["rel_alt"], -s["climb"])
        out += _ulog_msg(b"D", struct.pack("<H", ids[name]) + _ulog_pack(ULOG_FORMATS[name], vals))
    path.write_bytes(bytes(out))


if __name__ == "__main__":
    write_bin(HERE / "ardupilot_synthetic.BIN")
    write_ulg(HERE / "px4_synthetic.ulg")
    for p in ("ardupilot_synthetic.BIN", "px4_synthetic.ulg"):
        print(p, (HERE / p).stat().st_size, "bytes")
