"""Decoded telemetry -> MAVLink 2 as ground stations show it (``npulse receive --mavlink-out``).

Framing: MAVLink 2 (pymavlink's v2.0 ``common`` dialect), ``--mavlink-version 1`` for old links.

Identity (``--identity``; ``--sysid`` / ``--compid`` override its ids):

- ``companion`` (default): system 1 (ArduPilot's and PX4's default vehicle id: set ``--sysid`` to the
  drone's own), component 191 MAV_COMP_ID_ONBOARD_COMPUTER, HEARTBEAT type MAV_TYPE_ONBOARD_CONTROLLER,
  autopilot MAV_AUTOPILOT_INVALID. MAVProxy takes the first system it hears as its vehicle and keeps
  every message of that system in its state (tested: ``status`` lists our ATTITUDE). A ground station
  that already has that vehicle on another link attributes the messages to it as a component.
- ``vehicle``: component 1 MAV_COMP_ID_AUTOPILOT1, HEARTBEAT type ``--mav-type`` (default 2,
  quadrotor), autopilot MAV_AUTOPILOT_GENERIC, so a ground station that only creates vehicles for
  autopilot heartbeats (QGroundControl) creates one, with its attitude and battery instruments fed
  by our ATTITUDE / BATTERY_STATUS (not tested here: no QGC on this machine).

Messages (rule): a decoded value goes into the standard message it maps to, filled only with
values actually received (the latest of each channel); a field never received is MAVLink's
"unknown" where the message defines one, and the message is not sent while a field without an
"unknown" value is missing:

- attitude roll/pitch/yaw -> ATTITUDE once all three were received (rates: the latest gyroscope
  x/y/z when all three were received, else NaN);
- gyroscope + accelerometer + magnetometer -> SCALED_IMU (mG, mrad/s, mgauss) once all nine were;
- battery voltage/current/remaining -> BATTERY_STATUS on every battery value (unknown: voltages
  UINT16_MAX, current -1, remaining -1);
- every other value, and a value whose message is not complete yet -> NAMED_VALUE_FLOAT
  (``--named-values all``: every value also as NAMED_VALUE_FLOAT);
- texts -> STATUSTEXT; a HEARTBEAT per second of stream time.

``time_boot_ms`` is the stream (event) time in ms.

Drones (rule, ``sysid_for``): a message that names its drone d (``drone`` on the item: codebooks
with a transmitter-ID header, ``link.drone_ids``) is published as system ``sysid_map[d]`` when the
map has d (``--sysid-map 1=11,2=12``), else ``sysid_base + d`` (``--sysid-base``; default the run's
sysid - 1, so drone 1 is the run's ``--sysid``, drone 2 the next); a message naming no drone goes
out as the run's sysid. A sysid outside 1..255 is not published: counted in ``unmapped_drone``.
Every system has its own sequence numbers, its own latest values (ATTITUDE is only composed of one
drone's roll, pitch and yaw) and its own HEARTBEAT per second of stream time from its first
message; all share the identity's component, type and autopilot. LANDING_TARGET and
VISION_POSITION_ESTIMATE go out as the run's sysid.
"""

from __future__ import annotations

import math

from npulse.protocol.errors import NpulseError

from .relay import Item

MAV_COMP_ID_AUTOPILOT1 = 1
MAV_COMP_ID_ONBOARD_COMPUTER = 191
MAV_TYPE_QUADROTOR = 2
MAV_TYPE_ONBOARD_CONTROLLER = 18
MAV_AUTOPILOT_GENERIC = 0
MAV_AUTOPILOT_INVALID = 8
MAV_STATE_ACTIVE = 4
IDENTITIES = {
    "companion": dict(sysid=1, compid=MAV_COMP_ID_ONBOARD_COMPUTER, mav_type=MAV_TYPE_ONBOARD_CONTROLLER,
                      autopilot=MAV_AUTOPILOT_INVALID),
    "vehicle": dict(sysid=1, compid=MAV_COMP_ID_AUTOPILOT1, mav_type=MAV_TYPE_QUADROTOR,
                    autopilot=MAV_AUTOPILOT_GENERIC),
}
G0 = 9.80665
# the message kinds GroundPublisher counts in ``stats`` (besides heartbeats), in the order summaries name them
SENT_KINDS = ("attitude", "scaled_imu", "battery_status", "named_value_float", "statustext", "landing_target",
              "vision_position_estimate")


class GroundOutError(NpulseError):
    pass


def _dialect(version: int):
    if version == 2:
        from pymavlink.dialects.v20 import common
    elif version == 1:
        from pymavlink.dialects.v10 import common
    else:
        raise GroundOutError(f"--mavlink-version must be 1 or 2, not {version}")
    return common


class _Writer:
    """The file-like object pymavlink's MAVLink class writes frames to (counts send errors)."""

    def __init__(self, conn):
        self.conn = conn
        self.errors = 0

    def write(self, buf) -> None:
        try:
            self.conn.write(buf)
        except OSError:
            self.errors += 1  # e.g. nobody listening on a udp port: keep going


class GroundPublisher:
    def __init__(self, url: str, identity: str = "companion", sysid: int | None = None, compid: int | None = None,
                 mav_type: int | None = None, version: int = 2, named_values: str = "unmapped",
                 sysid_base: int | None = None, sysid_map: dict[int, int] | None = None):
        from pymavlink import mavutil

        if identity not in IDENTITIES:
            raise GroundOutError(f"--identity must be one of {', '.join(IDENTITIES)}, not {identity!r}")
        if named_values not in ("unmapped", "all"):
            raise GroundOutError("--named-values must be 'unmapped' or 'all'")
        ident = dict(IDENTITIES[identity])
        if sysid is not None:
            ident["sysid"] = sysid
        if compid is not None:
            ident["compid"] = compid
        if mav_type is not None:
            ident["mav_type"] = mav_type
        if not 1 <= ident["sysid"] <= 255 or not 0 <= ident["compid"] <= 255:
            raise GroundOutError(f"--sysid must be 1..255 and --compid 0..255, got {ident['sysid']}, {ident['compid']}")
        self.ident = ident
        self.identity = identity
        self.named_values = named_values
        self.dialect = _dialect(version)
        try:
            self.conn = mavutil.mavlink_connection(url, source_system=ident["sysid"],
                                                   source_component=ident["compid"], input=False)
        except Exception as exc:
            raise GroundOutError(f"cannot open MAVLink output {url!r}: {exc}") from None
        self.sysid_base = ident["sysid"] - 1 if sysid_base is None else int(sysid_base)
        self.sysid_map = {int(d): int(v) for d, v in (sysid_map or {}).items()}
        bad = {d: v for d, v in self.sysid_map.items() if not 1 <= v <= 255}
        if bad:
            raise GroundOutError(f"--sysid-map: system ids must be 1..255, got {bad}")
        self.out = _Writer(self.conn)
        self.url = url
        self.stats = {k: 0 for k in ("heartbeats",) + SENT_KINDS}
        self.stats["unmapped_drone"] = 0
        self.systems: dict[int, dict] = {}  # sysid -> {"mav", "latest", "drone"}
        self.next_hb_us: int | None = None
        self.mav = self._system(ident["sysid"], None)["mav"]
        self.latest = self.systems[ident["sysid"]]["latest"]

    def sysid_for(self, drone: int | None) -> int:
        """The system id of a message from ``drone`` (None: the run's sysid); see the module rule."""
        if drone is None:
            return self.ident["sysid"]
        return self.sysid_map.get(int(drone), self.sysid_base + int(drone))

    def _system(self, sysid: int, drone: int | None) -> dict:
        sys_ = self.systems.get(sysid)
        if sys_ is None:
            mav = self.dialect.MAVLink(self.out, srcSystem=sysid, srcComponent=self.ident["compid"])
            sys_ = self.systems[sysid] = {"mav": mav, "latest": {}, "drone": drone}
            if self.next_hb_us is not None:  # a system appearing mid-stream announces itself at once
                self._heartbeat(mav)
        elif sys_["drone"] is None and drone is not None:
            sys_["drone"] = drone
        return sys_

    @property
    def send_errors(self) -> int:
        return self.out.errors

    def summary(self) -> dict:
        drones = {str(v["drone"]): k for k, v in sorted(self.systems.items()) if v["drone"] is not None}
        return {**self.stats, "send_errors": self.out.errors, "identity": self.identity, **self.ident,
                "mavlink_version": 2 if "v20" in self.dialect.__name__ else 1, "drone_sysids": drones}

    def _heartbeat(self, mav) -> None:
        mav.heartbeat_send(self.ident["mav_type"], self.ident["autopilot"], 0, 0, MAV_STATE_ACTIVE)
        self.stats["heartbeats"] += 1

    def heartbeat(self) -> None:
        """One HEARTBEAT from every system published so far (the run's first)."""
        for s in self.systems.values():
            self._heartbeat(s["mav"])

    def stream_time(self, t_us: int) -> None:
        """One HEARTBEAT per second of stream time (the first at the first event)."""
        if self.next_hb_us is None:
            self.next_hb_us = int(t_us)
        while self.next_hb_us <= t_us:
            self.heartbeat()
            self.next_hb_us += 1_000_000

    def publish(self, item: Item) -> None:
        drone = getattr(item, "drone", None)
        sysid = self.sysid_for(drone)
        if not 1 <= sysid <= 255:
            self.stats["unmapped_drone"] += 1
            return
        sys_ = self._system(sysid, drone)
        mav = sys_["mav"]
        ms = max(0, int(item.t_us // 1000)) & 0xFFFFFFFF
        if item.kind != "value":
            text = (item.text or "").encode("ascii", "replace")[:50]
            mav.statustext_send(item.severity if item.severity is not None else 6, text)
            self.stats["statustext"] += 1
            return
        sent = False
        if item.sensor is not None and item.axis is not None:
            sys_["latest"][(item.sensor, item.axis)] = float(item.value)
            sent = self._standard(mav, sys_["latest"], item.sensor, ms)
        if not sent or self.named_values == "all":
            mav.named_value_float_send(ms, item.name.encode("ascii", "replace")[:10], float(item.value))
            self.stats["named_value_float"] += 1

    def _standard(self, mav, L: dict, sensor: str, ms: int) -> bool:
        def have(sensor: str) -> bool:
            return all((sensor, a) in L for a in "xyz")

        if sensor == "attitude" and have("attitude"):
            if have("gyroscope"):
                rates = tuple(L[("gyroscope", a)] for a in "xyz")
            else:
                rates = (math.nan,) * 3
            mav.attitude_send(ms, L[("attitude", "x")], L[("attitude", "y")], L[("attitude", "z")], *rates)
            self.stats["attitude"] += 1
            return True
        if sensor in ("gyroscope", "accelerometer", "magnetometer") and all(
                have(s) for s in ("gyroscope", "accelerometer", "magnetometer")):
            def i16(v):
                return int(max(-32768, min(32767, round(v))))
            acc = [i16(L[("accelerometer", a)] / G0 * 1e3) for a in "xyz"]
            gyr = [i16(L[("gyroscope", a)] * 1e3) for a in "xyz"]
            mag = [i16(L[("magnetometer", a)] * 10.0) for a in "xyz"]
            mav.scaled_imu_send(ms, *acc, *gyr, *mag)
            self.stats["scaled_imu"] += 1
            return True
        if sensor == "battery":
            v, c, r = (L.get(("battery", a)) for a in "xyz")
            volts = [0xFFFF] * 10
            if v is not None:
                volts[0] = int(max(0, min(0xFFFE, round(v * 1e3))))
            cur = -1 if c is None else int(max(-32767, min(32767, round(c * 1e2))))
            rem = -1 if r is None else int(max(0, min(100, round(r))))
            mav.battery_status_send(0, 0, 0, 0x7FFF, volts, cur, -1, -1, rem)
            self.stats["battery_status"] += 1
            return True
        return False

    def landing_target(self, t_us: int, pos_cam, target_num: int = 0, size_rad: tuple[float, float] = (0.0, 0.0)):
        """The beacon's position in the camera frame (OpenCV: x right, y down, z forward, metres) as
        LANDING_TARGET in MAV_FRAME_BODY_FRD for a down-looking camera whose image top points
        forward: x_frd = -y_cam, y_frd = x_cam, z_frd = z_cam; angles from the optical axis
        (angle_x = atan2(x_cam, z_cam), angle_y = atan2(y_cam, z_cam)); position_valid = 1."""
        x, y, z = (float(v) for v in pos_cam)
        dist = math.sqrt(x * x + y * y + z * z)
        self.mav.landing_target_send(int(t_us), target_num, self.dialect.MAV_FRAME_BODY_FRD, math.atan2(x, z),
                                     math.atan2(y, z), dist, size_rad[0], size_rad[1], -y, x, z, (1, 0, 0, 0),
                                     self.dialect.LANDING_TARGET_TYPE_VISION_FIDUCIAL, 1)
        self.stats["landing_target"] += 1

    def vision_position(self, t_us: int, xyz, rpy) -> None:
        """VISION_POSITION_ESTIMATE (the caller states the frame: ours is the beacon's, see pose)."""
        self.mav.vision_position_estimate_send(int(t_us), *(float(v) for v in xyz), *(float(v) for v in rpy))
        self.stats["vision_position_estimate"] += 1

    def close(self) -> None:
        try:
            self.conn.close()
        except Exception:  # pragma: no cover
            pass
