"""Decoded receiver messages -> telemetry items to publish (pure: driven by stream time only).

Rules (decision):

- Only messages with status ``ok`` are published (the others are counted by status).
- Mode 1 (value1, predefined, text on all LEDs): the receiver reports one message per LED track
  and, when two or more tracks saw it, a ``voted`` message across them. The voted one is
  published; the per-LED ones it covers are not. A per-LED message no vote covered within
  ``hold_us`` of stream time (only one track saw it, or the LEDs sent different offline messages:
  mode 2 predefined) is published itself, once per distinct content of an overlapping group.
- Mode 2 (value2 on LEDs 1-3, the sensor digit on LED 4): all LEDs start together, so a value is
  paired with the sensor message whose start is within ``pair_us`` (default G) of its own. A value
  whose sensor has not been seen ``pair_hold_us`` after it was decoded is published as ``M2_X``.
- LED IDs (mode 3) and lone sensor digits are not telemetry: counted, not published.
- Drones: an item carries the drone its message named (``Message.drone``, None where the codebook
  has no transmitter ID); a mode-2 value pairs only with a sensor digit of the same drone, and two
  drones sending the same content are two items.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

from npulse.protocol.codebook import Codebook

from .names import value_name

# MAV_SEVERITY
EMERGENCY, ALERT, CRITICAL, ERROR, WARNING, NOTICE, INFO = range(7)
_WARN_WORDS = ("low", "lost", "fault", "failure", "critical", "emergency", "breach", "error", "overheat",
               "failsafe", "warning", "abort", "failed", "obstacle", "collision", "wind", "vibration")
_CRIT_WORDS = ("critical", "emergency", "failure", "collision")


def severity_of(text: str) -> int:
    low = text.lower()
    if any(w in low for w in _CRIT_WORDS):
        return CRITICAL
    if any(w in low for w in _WARN_WORDS):
        return WARNING
    return NOTICE


@dataclass(frozen=True)
class Item:
    """One thing to publish: a value (NAMED_VALUE_FLOAT) or a text (STATUSTEXT)."""

    t_us: int  # stream time at which it was decoded
    start_us: int  # start of the transmission on the LEDs
    kind: str  # value | text
    name: str | None = None
    value: float | None = None
    sensor: str | None = None
    axis: str | None = None
    text: str | None = None
    severity: int | None = None
    source: str = "voted"  # voted | led | mode2
    tracks: tuple[int, ...] = ()
    drone: int | None = None  # the transmitter ID its message named (None: not known)

    def to_dict(self) -> dict:
        return {k: v for k, v in vars(self).items() if v is not None and v != ()}

    def describe(self) -> str:
        if self.kind == "value":
            return f"{self.name} = {self.value:g}"
        return f'"{self.text}"'


def _drone(m) -> int | None:
    """The drone a receiver message names (``Message.drone`` where the receiver has it), else None."""
    return getattr(m, "drone", None)


def _content_key(m) -> tuple:
    c = m.content
    return (c.kind, c.sensor, c.axis, c.value, c.text, _drone(m))


class Relay:
    def __init__(self, cb: Codebook, hold_us: int = 100_000, pair_us: int | None = None,
                 pair_hold_us: int = 1_000_000):
        self.cb = cb
        self.hold_us = hold_us
        self.pair_us = cb.link.G if pair_us is None else pair_us
        self.pair_hold_us = pair_hold_us
        self.now = 0
        self.mode1: list = []  # per-LED mode-1 candidates waiting for a vote
        self.values2: list = []  # value2 messages waiting for their sensor digit
        self.sensors: list = []  # recent sensor-digit messages (start_us, sensor)
        self.stats: Counter = Counter()

    def feed(self, m) -> list[Item]:
        """One receiver ``Message``; returns what is ready to publish."""
        self.now = max(self.now, int(m.t_us))
        out: list[Item] = []
        if m.status != "ok":
            self.stats[f"not_ok_{m.status}"] += 1
            return out + self.advance(self.now)
        k = m.content.kind
        if m.kind == "voted":
            out += self._voted(m)
        elif k in ("value1", "predefined", "text"):
            self.mode1.append(m)
        elif k == "value2":
            self.values2.append(m)
        elif k == "sensor":
            self.sensors.append(m)
            self.stats["sensor_digits"] += 1
        else:
            self.stats[f"ignored_{k}"] += 1
        return out + self.advance(self.now)

    def advance(self, now_us: int) -> list[Item]:
        """Stream time has reached ``now_us``: publish what waited long enough."""
        self.now = max(self.now, int(now_us))
        out = self._pair(final=False)
        out += self._release(lambda m: self.now - m.t_us > self.hold_us)
        self.sensors = [s for s in self.sensors if self.now - s.t_us <= 10 * self.pair_hold_us]
        return out

    def flush(self) -> list[Item]:
        out = self._pair(final=True)
        return out + self._release(lambda m: True)

    # -- mode 1 ----------------------------------------------------------------------------
    def _voted(self, v) -> list[Item]:
        covered = [m for m in self.mode1 if m.track in v.tracks and m.start_us <= v.end_us and m.end_us >= v.start_us]
        self.mode1 = [m for m in self.mode1 if not any(m is c for c in covered)]
        self.stats["voted"] += 1
        self.stats["covered_by_vote"] += len(covered)
        return [self._item(v, "voted")]

    def _release(self, ready) -> list[Item]:
        due = [m for m in self.mode1 if ready(m)]
        if not due:
            return []
        self.mode1 = [m for m in self.mode1 if not ready(m)]
        out: list[Item] = []
        groups: list[list] = []
        for m in sorted(due, key=lambda m: m.start_us):
            if groups and m.start_us <= max(g.end_us for g in groups[-1]):
                groups[-1].append(m)
            else:
                groups.append([m])
        for g in groups:
            seen = set()
            for m in g:
                key = _content_key(m)
                if key in seen:
                    self.stats["duplicates"] += 1
                    continue
                seen.add(key)
                out.append(self._item(m, "led"))
        return out

    # -- mode 2 ----------------------------------------------------------------------------
    def _pair(self, final: bool) -> list[Item]:
        out, keep = [], []
        for m in self.values2:
            s = min((s for s in self.sensors if abs(s.start_us - m.start_us) <= self.pair_us
                     and _drone(s) == _drone(m)),
                    key=lambda s: abs(s.start_us - m.start_us), default=None)
            if s is not None:
                out.append(self._item(m, "mode2", sensor=s.content.sensor, tracks=(m.track, s.track)))
            elif final or self.now - m.t_us > self.pair_hold_us:
                self.stats["unpaired_values"] += 1
                out.append(self._item(m, "mode2", sensor=None))
            else:
                keep.append(m)
        self.values2 = keep
        return out

    def _item(self, m, source: str, sensor: str | None = "", tracks: tuple[int, ...] | None = None) -> Item:
        c = m.content
        tr = tuple(tracks if tracks is not None else (m.tracks or ((m.track,) if m.track is not None else ())))
        tr = tuple(t for t in tr if t is not None)
        if c.kind in ("value1", "value2"):
            sensor = c.sensor if sensor == "" else sensor
            self.stats["values"] += 1
            return Item(int(m.t_us), int(m.start_us), "value", value_name(self.cb, sensor, c.axis), float(c.value),
                        sensor, c.axis, source=source, tracks=tr, drone=_drone(m))
        self.stats["texts"] += 1
        return Item(int(m.t_us), int(m.start_us), "text", text=c.text, severity=severity_of(c.text or ""),
                    source=source, tracks=tr, drone=_drone(m))
