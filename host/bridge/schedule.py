"""The online scheme as a pure function of (inputs, period): what goes out in which slot.

Inputs are, in stream-time order, ``Reading``s (``host.telemetry``), ``Heartbeat``s of the vehicle
and ``Tick``s (the clock advancing without a message, so that a silent link is noticed live).
Stream time is the MAVLink message time (the log's timestamps on replay, the receive time live).

Rules (decision, documented in the CLI help):

- Slots: the first at ``t0 + first_delay_s`` (t0: the first input; default min(1 s, period)), then
  every ``period_s``. A slot fires once an input later than it arrives, so it sees every reading up
  to its time. If more than one slot is due at once (a gap in the stream), the missed ones are
  skipped and counted (``slots_missed``): stale values are not sent in a burst.
- Each slot sends one message: a pending event first (oldest first), else the next telemetry item
  in round-robin: mode 1 one channel (``sensor axis value``), mode 2 one sensor with its x, y, z.
  Unavailable values (SPEC Sect. 3, the firmware's rule too): a channel without a finite value
  (none received, a MAVLink "unknown" sentinel, NaN/inf) is not sent: mode 1 passes the channel
  over, mode 2 sends the sensor with that axis's LED dark (``Planned.values`` holds only the axes
  sent; the host link carries NaN for the others) and passes over a sensor with no axis at all.
  A slot with nothing to send is counted (``slots_empty``).
- Latest value of a channel: among its allowed source messages, the first in ``FIELDS`` order whose
  value is at most ``stale_s`` old; if none is, the most recent one. Non-finite values are ignored
  and counted.
- Events, sent as mode-1 predefined messages: "Low battery" when the battery voltage falls below
  ``low_battery_v`` or the remaining charge below ``low_battery_pct`` (re-armed once it is back
  above threshold + hysteresis); "Telemetry link lost" when no vehicle HEARTBEAT came for
  ``link_timeout_s`` (since t0 or the last one; re-armed by the next heartbeat).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Iterable, Sequence

import numpy as np

from npulse.host.telemetry import FIELDS, Reading

from .fields import AXES, Channel, sensors_of

LOW_BATTERY = "Low battery"
LINK_LOST = "Telemetry link lost"
_PRIORITY = {m: i for i, m in enumerate(dict.fromkeys(f.msg for f in FIELDS))}


@dataclass(frozen=True)
class Heartbeat:
    time_s: float


@dataclass(frozen=True)
class Tick:
    time_s: float


@dataclass(frozen=True)
class EventConfig:
    low_battery_v: float | None = None
    low_battery_pct: float | None = 20.0
    link_timeout_s: float | None = 3.0
    hysteresis_v: float = 0.2
    hysteresis_pct: float = 5.0


@dataclass(frozen=True)
class SourceValue:
    """One value as read (SI units) and as sent on the wire (rounded to float32)."""

    sensor: str
    axis: str
    value: float
    msg: str
    time_s: float

    @property
    def sent(self) -> float:
        return to_f32(self.value)


def to_f32(x: float) -> float:
    """The float32 the host link carries (finite values beyond its range clamp to +/-3e38, which
    float5 then saturates to +/-9.99e9)."""
    return float(np.float32(min(max(float(x), -3.0e38), 3.0e38)))


@dataclass(frozen=True)
class Planned:
    """One slot's message. kind: value1 (mode 1), value2 (mode 2), predefined (an event)."""

    slot: int
    time_s: float
    kind: str
    sensor: str | None = None
    values: tuple[SourceValue, ...] = ()
    text: str | None = None
    event: str | None = None

    def describe(self) -> str:
        if self.kind == "predefined":
            return f'"{self.text}" ({self.event})'
        vals = ", ".join(f"{v.axis}={v.value:.6g}" for v in self.values)
        return f"{self.sensor} {vals} ({'/'.join(dict.fromkeys(v.msg for v in self.values))})"


@dataclass
class ScheduleStats:
    inputs: int = 0
    readings: int = 0
    heartbeats: int = 0
    nonfinite: int = 0
    slots: int = 0
    slots_empty: int = 0
    slots_missed: int = 0
    planned: int = 0
    events: int = 0

    def to_dict(self) -> dict:
        return dict(vars(self))


@dataclass
class Scheduler:
    channels: Sequence[Channel]
    mode: int = 1
    period_s: float = 3.0
    events: EventConfig = field(default_factory=EventConfig)
    first_delay_s: float | None = None
    stale_s: float | None = None

    def __post_init__(self) -> None:
        if self.mode not in (1, 2):
            raise ValueError("the bridge sends mode 1 or mode 2 messages")
        if not self.period_s > 0:
            raise ValueError("period must be > 0")
        self.channels = list(self.channels)
        self.by_key = {c.key: c for c in self.channels}
        self.items: list = self.channels if self.mode == 1 else sensors_of(self.channels)
        self.next_item = 0
        self.latest: dict[tuple[str, str], dict[str, SourceValue]] = {}
        self.pending: deque[tuple[float, str, str]] = deque()  # (time, text, event)
        self.t0: float | None = None
        self.now: float | None = None
        self.slot = 0
        self.last_hb: float | None = None
        self.link_lost = False
        self.low_batt = False
        self.stats = ScheduleStats()
        if self.first_delay_s is None:
            self.first_delay_s = min(1.0, self.period_s)
        if self.stale_s is None:
            self.stale_s = max(2.0, 2 * self.period_s)

    # -- input -----------------------------------------------------------------------------
    def push(self, item: Reading | Heartbeat | Tick) -> list[Planned]:
        """Add one input (in time order); returns the slots it completed."""
        t = float(item.time_s)
        if self.t0 is None:
            self.t0 = t
        if self.now is not None and t < self.now:
            t = self.now  # never let time run backwards (out-of-order timestamps)
        self.now = t
        self.stats.inputs += 1
        out: list[Planned] = []
        self._check_link(t)
        out += self._fire_due(t)
        if isinstance(item, Reading):
            self._record(item, t)
        elif isinstance(item, Heartbeat):
            self.stats.heartbeats += 1
            self.last_hb = t
            self.link_lost = False
        return out

    def _check_link(self, t: float) -> None:
        timeout = self.events.link_timeout_s
        if timeout is None or self.link_lost:
            return
        since = self.last_hb if self.last_hb is not None else self.t0
        if t - since > timeout:
            self.link_lost = True
            self._raise(since + timeout, LINK_LOST, "link_lost")

    def _record(self, r: Reading, t: float) -> None:
        if not math.isfinite(r.value):
            self.stats.nonfinite += 1
            return
        self.stats.readings += 1
        self.latest.setdefault((r.sensor, r.axis), {})[r.msg] = SourceValue(r.sensor, r.axis, r.value, r.msg, t)
        if r.sensor == "battery":
            self._check_battery(r, t)

    def _check_battery(self, r: Reading, t: float) -> None:
        ev = self.events
        if r.axis == "x" and ev.low_battery_v is not None and r.value > 0:
            low, clear = r.value < ev.low_battery_v, r.value >= ev.low_battery_v + ev.hysteresis_v
        elif r.axis == "z" and ev.low_battery_pct is not None and r.value >= 0:
            low, clear = r.value < ev.low_battery_pct, r.value >= ev.low_battery_pct + ev.hysteresis_pct
        else:
            return
        if low and not self.low_batt:
            self.low_batt = True
            self._raise(t, LOW_BATTERY, "low_battery")
        elif clear and self.low_batt:
            # re-arm only when no battery indicator is low any more
            others = [v for (s, a), src in self.latest.items() if s == "battery" for v in src.values()]
            if not any(self._is_low(v) for v in others):
                self.low_batt = False

    def _is_low(self, v: SourceValue) -> bool:
        ev = self.events
        if v.axis == "x" and ev.low_battery_v is not None and v.value > 0:
            return v.value < ev.low_battery_v + ev.hysteresis_v
        if v.axis == "z" and ev.low_battery_pct is not None and v.value >= 0:
            return v.value < ev.low_battery_pct + ev.hysteresis_pct
        return False

    def _raise(self, t: float, text: str, event: str) -> None:
        self.stats.events += 1
        self.pending.append((t, text, event))

    # -- slots -----------------------------------------------------------------------------
    def slot_time(self, k: int) -> float:
        return self.t0 + self.first_delay_s + k * self.period_s

    def _fire_due(self, t: float) -> list[Planned]:
        out = []
        while self.t0 is not None and self.slot_time(self.slot) < t:
            extra = max(0, math.ceil((t - self.slot_time(self.slot)) / self.period_s) - 1)
            while extra and self.slot_time(self.slot + extra) >= t:
                extra -= 1  # rounding
            if extra:
                self.stats.slots_missed += extra
                self.slot += extra
            p = self._fire(self.slot_time(self.slot))
            if p is not None:
                out.append(p)
            self.slot += 1
        return out

    def _fire(self, ts: float) -> Planned | None:
        self.stats.slots += 1
        if self.pending and self.pending[0][0] <= ts:
            _, text, event = self.pending.popleft()
            self.stats.planned += 1
            return Planned(self.slot, ts, "predefined", text=text, event=event)
        n = len(self.items)
        for k in range(n):
            i = (self.next_item + k) % n
            p = self._telemetry(self.items[i], ts)
            if p is not None:
                self.next_item = (i + 1) % n
                self.stats.planned += 1
                return p
        self.stats.slots_empty += 1
        return None

    def _value(self, ch: Channel, ts: float, prefer: str | None = None) -> SourceValue | None:
        src = self.latest.get(ch.key)
        if not src:
            return None
        cands = [v for m, v in src.items() if not ch.sources or m in ch.sources]
        if not cands:
            return None
        if prefer is not None:
            for v in cands:
                if v.msg == prefer and ts - v.time_s <= self.stale_s:
                    return v
        fresh = [v for v in cands if ts - v.time_s <= self.stale_s]
        if fresh:
            return min(fresh, key=lambda v: _PRIORITY.get(v.msg, 99))
        return max(cands, key=lambda v: v.time_s)

    def _telemetry(self, item, ts: float) -> Planned | None:
        if self.mode == 1:
            v = self._value(item, ts)
            if v is None:
                return None
            return Planned(self.slot, ts, "value1", item.sensor, (v,))
        sensor = item
        chans = [self.by_key.get((sensor, a), Channel(sensor, a, self._sources_of(sensor))) for a in AXES]
        first = [self._value(c, ts) for c in chans]
        have = [v for v in first if v is not None]
        if not have:
            return None
        # prefer one message for all axes (the one of the first axis with a value), where it is fresh;
        # axes without a value stay dark
        vals = tuple(v for v in (self._value(c, ts, prefer=have[0].msg) for c in chans) if v is not None)
        return Planned(self.slot, ts, "value2", sensor, vals)

    def _sources_of(self, sensor: str) -> tuple[str, ...]:
        """Mode 2 fills axes not listed in --fields from the sources of the sensor's listed axes."""
        srcs = [c.sources for c in self.channels if c.sensor == sensor]
        if any(not s for s in srcs):
            return ()
        return tuple(dict.fromkeys(m for s in srcs for m in s))


def schedule(inputs: Iterable[Reading | Heartbeat | Tick], channels: Sequence[Channel], mode: int = 1,
             period_s: float = 3.0, events: EventConfig | None = None, first_delay_s: float | None = None,
             end_s: float | None = None) -> list[Planned]:
    """The planned messages for a whole input sequence (pure: no clock, no I/O). ``end_s``: also
    fire the slots up to this stream time (as a final Tick would)."""
    s = Scheduler(channels, mode, period_s, events or EventConfig(), first_delay_s)
    out: list[Planned] = []
    for x in inputs:
        out += s.push(x)
    if end_s is not None:
        out += s.push(Tick(end_s))
    return out
