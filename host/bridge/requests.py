"""The bridge asks the autopilot for the messages its fields need (live MAVLink sources only).

ArduPilot streams only what its SRx_ parameters or a ground station request; PX4 what its
mavlink profile sets. So, as a ground station does (decisions):

- a GCS-style HEARTBEAT (type MAV_TYPE_GCS, autopilot MAV_AUTOPILOT_INVALID) once per second from
  the bridge's own id (system 255, component 190 MAV_COMP_ID_MISSIONPLANNER, pymavlink's default);
- at the first vehicle HEARTBEAT (autopilot != INVALID, type != GCS) its system/component become
  the target, and for each needed message type (the first mapped message of each selected
  channel, or the channel's ``MESSAGE`` restriction: ``needed_messages``) a COMMAND_LONG
  MAV_CMD_SET_MESSAGE_INTERVAL (511; param1 the message id, param2 the interval in µs, ``rate_hz``
  default 10 Hz) is sent;
- a COMMAND_ACK with result ACCEPTED settles a message; any other result (UNSUPPORTED, DENIED,
  FAILED...) or no ACK within ``ack_timeout_s`` (1 s) after ``retries`` (2) resends switches that
  message to the fallback: REQUEST_DATA_STREAM (start, ``rate_hz``) for the stream group that
  carries it (ArduPilot's grouping: RAW_SENSORS, EXTENDED_STATUS, POSITION, EXTRA1, EXTRA3);
- a requested message not seen for ``refresh_s`` (5 s) is requested again (a rebooted vehicle
  forgets the intervals), counted ``refreshes``.

Driven by ``pump(now)`` from the bridge loop and by pymavlink's ``message_hooks`` (every received
message), so the source keeps its own reading loop.
"""

from __future__ import annotations

import time

from npulse.host.telemetry import FIELDS

MAV_TYPE_GCS = 6
MAV_AUTOPILOT_INVALID = 8
MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_RESULT_ACCEPTED = 0
# MAV_DATA_STREAM ids (ArduPilot's grouping of the messages we map)
STREAM_OF = {"RAW_IMU": 1, "SCALED_IMU": 1, "SCALED_IMU2": 1, "SYS_STATUS": 2, "GLOBAL_POSITION_INT": 6,
             "ATTITUDE": 10, "BATTERY_STATUS": 12}


def needed_messages(channels) -> list[str]:
    """The message types to ask for: each channel's restriction, else its first mapped message in
    ``FIELDS`` order, except that the battery asks for SYS_STATUS: every autopilot streams it with
    the same three battery fields, while BATTERY_STATUS (preferred when it comes, the firmware's
    rule) exists only where a battery monitor is configured."""
    out: list[str] = []
    for ch in channels:
        if ch.sources:
            out += list(ch.sources)
            continue
        mapped = [f.msg for f in FIELDS if f.sensor == ch.sensor and f.axis == ch.axis]
        if mapped:
            out.append("SYS_STATUS" if "SYS_STATUS" in mapped else mapped[0])
    return list(dict.fromkeys(out))


class StreamRequester:
    def __init__(self, conn, messages, rate_hz: float = 10.0, ack_timeout_s: float = 1.0, retries: int = 2,
                 refresh_s: float = 5.0, clock=time.monotonic):
        self.conn = conn
        self.mav = conn.mav
        self.messages = list(messages)
        self.rate_hz = float(rate_hz)
        self.ack_timeout_s = ack_timeout_s
        self.retries = retries
        self.refresh_s = refresh_s
        self.clock = clock
        self.target: tuple[int, int] | None = None
        self.next_hb = None
        # message -> state: pending (interval sent, waiting for ACK) | interval | stream
        self.state: dict[str, str] = {}
        self.sent_at: dict[str, float] = {}
        self.attempts: dict[str, int] = {}
        self.last_seen: dict[str, float] = {}
        self.stats = {"heartbeats": 0, "set_message_interval": 0, "acks_accepted": 0, "acks_refused": 0,
                      "ack_timeouts": 0, "request_data_stream": 0, "refreshes": 0, "send_errors": 0}
        self.ids = {}
        for name in self.messages:
            cls = self.mav.__class__  # the dialect module of this connection's MAVLink object
            mod = __import__(cls.__module__, fromlist=["x"])
            self.ids[name] = getattr(mod, f"MAVLINK_MSG_ID_{name}")
        conn.message_hooks.append(self._hook)

    def _send(self, fn, *a) -> bool:
        try:
            fn(*a)
            return True
        except OSError:
            self.stats["send_errors"] += 1
            return False

    def _hook(self, _conn, msg) -> None:
        t = msg.get_type()
        now = self.clock()
        if t == "HEARTBEAT":
            if self.target is None and msg.type != MAV_TYPE_GCS and msg.autopilot != MAV_AUTOPILOT_INVALID:
                self.target = (msg.get_srcSystem(), msg.get_srcComponent())
                for name in self.messages:
                    self._request_interval(name, now)
        elif t == "COMMAND_ACK" and msg.command == MAV_CMD_SET_MESSAGE_INTERVAL:
            pending = [n for n in self.messages if self.state.get(n) == "pending"]
            if not pending:
                return
            name = pending[0]  # ACKs come in request order (one command in flight per message)
            if msg.result == MAV_RESULT_ACCEPTED:
                self.state[name] = "interval"
                self.stats["acks_accepted"] += 1
            else:
                self.stats["acks_refused"] += 1
                self._request_stream(name, now)
        elif t in self.ids:
            self.last_seen[t] = now

    def _request_interval(self, name: str, now: float) -> None:
        sysid, compid = self.target
        interval_us = int(1e6 / self.rate_hz)
        if self._send(self.mav.command_long_send, sysid, compid, MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                      float(self.ids[name]), float(interval_us), 0, 0, 0, 0, 0):
            self.stats["set_message_interval"] += 1
        self.state[name] = "pending"
        self.sent_at[name] = now
        self.attempts[name] = self.attempts.get(name, 0) + 1

    def _request_stream(self, name: str, now: float) -> None:
        sysid, compid = self.target
        stream = STREAM_OF.get(name, 0)
        if self._send(self.mav.request_data_stream_send, sysid, compid, stream, max(1, int(round(self.rate_hz))), 1):
            self.stats["request_data_stream"] += 1
        self.state[name] = "stream"
        self.sent_at[name] = now

    def pump(self, now: float | None = None) -> None:
        now = self.clock() if now is None else now
        if self.next_hb is None or now >= self.next_hb:
            if self._send(self.mav.heartbeat_send, MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, 0, 0, 0):
                self.stats["heartbeats"] += 1
            self.next_hb = now + 1.0
        if self.target is None:
            return
        for name in self.messages:
            st = self.state.get(name)
            if st == "pending" and now - self.sent_at[name] > self.ack_timeout_s:
                if self.attempts[name] <= self.retries:
                    self._request_interval(name, now)
                else:
                    self.stats["ack_timeouts"] += 1
                    self._request_stream(name, now)
            elif st in ("interval", "stream"):
                seen = self.last_seen.get(name, self.sent_at[name])
                if now - max(seen, self.sent_at[name]) > self.refresh_s:
                    self.stats["refreshes"] += 1
                    if st == "interval":
                        self.attempts[name] = 0
                        self._request_interval(name, now)
                    else:
                        self._request_stream(name, now)

    def summary(self) -> dict:
        return {**self.stats, "target": list(self.target) if self.target else None, "messages": self.messages,
                "state": dict(self.state), "rate_hz": self.rate_hz}

    def close(self) -> None:
        try:
            self.conn.message_hooks.remove(self._hook)
        except ValueError:
            pass
