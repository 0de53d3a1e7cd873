"""MAVLink names of decoded values (NAMED_VALUE_FLOAT ``name``, at most 10 characters).

``PREFIX_CHANNEL``: GYRO_X, ACC_Z, MAG_Y, ATT_ROLL, ATT_PITCH, ATT_YAW, BATT_VOLT, BATT_CURR,
BATT_REM, ALT_REL, ALT_MSL, ALT_CLIMB. Sensors and channels not in the tables below use their
first letters; the result is cut to 10 characters. A mode-2 value whose sensor digit was not
received is named ``M2_X`` (``M2_Y``, ``M2_Z``).
"""

from __future__ import annotations

from npulse.protocol.codebook import Codebook
from npulse.protocol.errors import EncodeError

MAX_NAME = 10
SENSOR_PREFIX = {"gyroscope": "GYRO", "accelerometer": "ACC", "magnetometer": "MAG", "attitude": "ATT",
                 "battery": "BATT", "altitude": "ALT"}
CHANNEL_ABBR = {"roll": "ROLL", "pitch": "PITCH", "yaw": "YAW", "voltage": "VOLT", "current": "CURR",
                "remaining": "REM", "relative": "REL", "msl": "MSL", "climb": "CLIMB"}
AXES = ("x", "y", "z")


def value_name(cb: Codebook | None, sensor: str | None, axis: str) -> str:
    if sensor is None:
        return f"M2_{axis.upper()}"[:MAX_NAME]
    prefix = SENSOR_PREFIX.get(sensor, sensor.upper()[:4])
    channel = axis
    if cb is not None:
        try:
            chans = cb.sensor(sensor).channels
            channel = chans[AXES.index(axis)] if axis in AXES and AXES.index(axis) < len(chans) else axis
        except EncodeError:
            pass
    ch = CHANNEL_ABBR.get(channel.lower(), channel.upper()[:5])
    return f"{prefix}_{ch}"[:MAX_NAME]
