"""``--fields``: which telemetry channels the bridge sends.

A channel is a (sensor, axis) of the codebook's sensor table (``host.telemetry.FIELDS`` maps the
MAVLink fields onto them). Accepted entries (case-insensitive, comma- or space-separated):

- ``all``: the default set below;
- a sensor, ``attitude`` (``att``), ``gyroscope`` (``gyro``), ``accelerometer`` (``accel``, ``acc``),
  ``magnetometer`` (``mag``), ``battery`` (``batt``), ``altitude`` (``alt``): its three axes;
- ``SENSOR.CHANNEL``: one axis, by ``x``/``y``/``z`` or by the codebook's channel name
  (``attitude.roll``, ``battery.voltage``, ``battery.remaining``, ``altitude.relative``);
- ``MESSAGE.field`` (upper case as MAVLink spells it: ``ATTITUDE.roll``, ``RAW_IMU.xgyro``, ``BATTERY_STATUS.voltages``,
  ``GLOBAL_POSITION_INT.relative_alt``): that channel, taken from that message only;
- ``MESSAGE`` (``SCALED_IMU2``): every mapped field of that message, from that message only.

Without a message restriction a channel takes its value from whichever mapped message has a fresh
one, preferring the order of ``FIELDS`` (SCALED_IMU, RAW_IMU, SCALED_IMU2; BATTERY_STATUS,
SYS_STATUS: the firmware's order). Mode 2 sends whole sensors: an entry naming one axis selects its sensor.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Sequence

from npulse.host.telemetry import FIELDS, MESSAGE_TYPES
from npulse.protocol.codebook import Codebook
from npulse.protocol.errors import EncodeError

from .errors import FieldSpecError

AXES = ("x", "y", "z")
SENSOR_ALIASES = {
    "attitude": "attitude", "att": "attitude",
    "gyroscope": "gyroscope", "gyro": "gyroscope",
    "accelerometer": "accelerometer", "accel": "accelerometer", "acc": "accelerometer",
    "magnetometer": "magnetometer", "mag": "magnetometer",
    "battery": "battery", "batt": "battery",
    "altitude": "altitude", "alt": "altitude",
}
# The list: attitude roll/pitch/yaw, IMU gyro/accel/mag, battery voltage and remaining,
# relative altitude.
DEFAULT_FIELDS = ("attitude", "gyroscope", "accelerometer", "magnetometer", "battery.voltage",
                  "battery.remaining", "altitude.relative")


@dataclass(frozen=True)
class Channel:
    sensor: str  # codebook sensor name
    axis: str  # x | y | z
    sources: tuple[str, ...] = ()  # MAVLink message types allowed; empty: any mapped one

    @property
    def key(self) -> tuple[str, str]:
        return (self.sensor, self.axis)


def split_specs(specs: Iterable[str] | None) -> list[str]:
    out: list[str] = []
    for s in specs or ():
        out += [p.strip() for p in s.replace(",", " ").split() if p.strip()]
    return out


def _channel_names(cb: Codebook, sensor: str) -> dict[str, str]:
    """channel name / axis letter -> axis letter for one sensor of the codebook."""
    s = cb.sensor(sensor)
    names = {a: a for a in AXES}
    for a, ch in zip(AXES, s.channels):
        names[ch.lower()] = a
    return names


def _resolve_one(cb: Codebook, spec: str) -> list[Channel]:
    low = spec.lower()
    if low == "all":
        return [c for d in DEFAULT_FIELDS for c in _resolve_one(cb, d)]
    msg_types = {m.lower(): m for m in MESSAGE_TYPES}
    head, _, tail = spec.partition(".")
    # MESSAGE as MAVLink spells it (ATTITUDE.roll) first, then sensors (attitude.roll), then any case
    if head in MESSAGE_TYPES or (head.lower() not in SENSOR_ALIASES and head.lower() in msg_types):
        msg = msg_types[head.lower()]
        rows = [f for f in FIELDS if f.msg == msg and (not tail or f.field.lower() == tail.lower())]
        if not rows:
            known = ", ".join(f.field for f in FIELDS if f.msg == msg)
            raise FieldSpecError(f"--fields {spec!r}: {msg} has no mapped field {tail!r} (mapped: {known})")
        return [Channel(f.sensor, f.axis, (msg,)) for f in rows]
    sensor = SENSOR_ALIASES.get(head.lower())
    if sensor is None:
        raise FieldSpecError(
            f"--fields {spec!r}: not a sensor ({', '.join(sorted(set(SENSOR_ALIASES.values())))}), "
            f"SENSOR.CHANNEL, MESSAGE or MESSAGE.field ({', '.join(MESSAGE_TYPES)})")
    try:
        names = _channel_names(cb, sensor)
    except EncodeError as exc:
        raise FieldSpecError(f"--fields {spec!r}: {exc}") from None
    if not tail:
        return [Channel(sensor, a) for a in AXES]
    axis = names.get(tail.lower())
    if axis is None:
        raise FieldSpecError(f"--fields {spec!r}: {sensor} has no channel {tail!r} "
                             f"(channels: {', '.join(n for n in names if n not in AXES)}, or x, y, z)")
    return [Channel(sensor, axis)]


def parse_fields(cb: Codebook, specs: Sequence[str] | None) -> list[Channel]:
    """The channels selected by ``specs`` (default: ``DEFAULT_FIELDS``), in order, merged.

    A channel named twice keeps its first position; its allowed sources are the union (any
    unrestricted entry makes it unrestricted)."""
    entries = split_specs(specs) or list(DEFAULT_FIELDS)
    out: dict[tuple[str, str], Channel] = {}
    for spec in entries:
        for ch in _resolve_one(cb, spec):
            try:
                cb.sensor(ch.sensor)
            except EncodeError as exc:
                raise FieldSpecError(f"--fields {spec!r}: {exc}") from None
            old = out.get(ch.key)
            if old is None:
                out[ch.key] = ch
            elif old.sources and ch.sources:
                out[ch.key] = Channel(ch.sensor, ch.axis, tuple(dict.fromkeys(old.sources + ch.sources)))
            else:
                out[ch.key] = Channel(ch.sensor, ch.axis, ())
    return list(out.values())


def sensors_of(channels: Sequence[Channel]) -> list[str]:
    """The sensors of the channels, in first-seen order (the mode-2 rotation)."""
    return list(dict.fromkeys(c.sensor for c in channels))


def channel_label(cb: Codebook, sensor: str, axis: str) -> str:
    """``attitude.roll``, ``gyroscope.x``: the codebook's channel name of an axis."""
    try:
        chans = cb.sensor(sensor).channels
        return f"{sensor}.{chans[AXES.index(axis)]}"
    except (EncodeError, ValueError, IndexError):
        return f"{sensor}.{axis}"
