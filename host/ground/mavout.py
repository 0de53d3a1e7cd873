"""Re-publish decoded telemetry as MAVLink, under npulse's own system id.

- a value -> ``NAMED_VALUE_FLOAT`` (``time_boot_ms`` = stream time in ms, ``name`` <= 10 chars);
- a predefined or spelled message -> ``STATUSTEXT`` (severity from ``relay.severity_of``);
- ``HEARTBEAT`` once per second of stream time: type MAV_TYPE_ONBOARD_CONTROLLER, autopilot
  MAV_AUTOPILOT_INVALID, state MAV_STATE_ACTIVE, so ground stations list npulse as a component.

Default identity: system 42, component MAV_COMP_ID_ONBOARD_COMPUTER (191). The URL is a pymavlink
connection string opened for output: ``udpout:127.0.0.1:14550`` (QGroundControl and MAVProxy
listen there), ``udp:HOST:PORT`` (the same: sends), ``tcp:HOST:PORT``, ``tcpin:0.0.0.0:5760``, or a
serial device.
"""

from __future__ import annotations

from npulse.protocol.errors import NpulseError

from .relay import Item

DEFAULT_SYSID = 42
MAV_COMP_ID_ONBOARD_COMPUTER = 191
MAV_TYPE_ONBOARD_CONTROLLER = 18
MAV_AUTOPILOT_INVALID = 8
MAV_STATE_ACTIVE = 4


class MavlinkOutError(NpulseError):
    pass


class MavlinkPublisher:
    def __init__(self, url: str, sysid: int = DEFAULT_SYSID, compid: int = MAV_COMP_ID_ONBOARD_COMPUTER):
        from pymavlink import mavutil

        if not 1 <= sysid <= 255 or not 0 <= compid <= 255:
            raise MavlinkOutError(f"--sysid must be 1..255 and --compid 0..255, got {sysid}, {compid}")
        try:
            self.conn = mavutil.mavlink_connection(url, source_system=sysid, source_component=compid, input=False)
        except Exception as exc:
            raise MavlinkOutError(f"cannot open MAVLink output {url!r}: {exc}") from None
        self.url = url
        self.stats = {"heartbeats": 0, "named_value_float": 0, "statustext": 0, "send_errors": 0}
        self.next_hb_us: int | None = None

    def _send(self, fn, *a, key: str) -> None:
        try:
            fn(*a)
            self.stats[key] += 1
        except OSError:
            self.stats["send_errors"] += 1  # e.g. nobody listening on a udp port: keep going

    def heartbeat(self) -> None:
        self._send(self.conn.mav.heartbeat_send, MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID, 0, 0,
                   MAV_STATE_ACTIVE, key="heartbeats")

    def stream_time(self, t_us: int) -> None:
        """One HEARTBEAT per second of stream time (the first at the first event)."""
        if self.next_hb_us is None:
            self.next_hb_us = int(t_us)
        while self.next_hb_us <= t_us:
            self.heartbeat()
            self.next_hb_us += 1_000_000

    def publish(self, item: Item) -> None:
        ms = max(0, int(item.t_us // 1000)) & 0xFFFFFFFF
        if item.kind == "value":
            self._send(self.conn.mav.named_value_float_send, ms, item.name.encode("ascii", "replace")[:10],
                       float(item.value), key="named_value_float")
        else:
            text = (item.text or "").encode("ascii", "replace")[:50]
            self._send(self.conn.mav.statustext_send, item.severity if item.severity is not None else 6, text,
                       key="statustext")

    def close(self) -> None:
        try:
            self.conn.close()
        except Exception:  # pragma: no cover
            pass
