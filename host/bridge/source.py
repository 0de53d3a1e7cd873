"""MAVLink input for the bridge: any pymavlink connection string, or a log replayed (a .tlog here;
ArduPilot dataflash .BIN and PX4 ULog .ulg files in ``autopilot.py``; other files are refused).

URL forms: ``udpin:0.0.0.0:14550`` / ``udp:HOST:PORT`` (listen), ``udpout:HOST:PORT``, ``tcp:HOST:PORT``,
``tcpin:...``, a serial device ``/dev/ttyACM0`` with ``--mavlink-baud`` or written ``/dev/ttyACM0:57600``
(or ``,57600``), or a telemetry log file (``.tlog``): replayed at the log's own pace, or as fast as
possible with ``fast=True``.

Bad input is skipped and counted, never raised: pymavlink (robust parsing) returns the bytes it
cannot parse as ``BAD_DATA`` pseudo-messages (bad prefix, bad CRC, truncated frames), counted in
``stats['bad']``; its own receive-error counter is reported as ``stats['receive_errors']``.
Heartbeats count only when they come from a vehicle (autopilot != MAV_AUTOPILOT_INVALID and type
!= MAV_TYPE_GCS): a ground station's own heartbeats in a QGC log must not hide a lost vehicle link.
Values come from one system/component, the autopilot, by the firmware's rule (firmware/README.md
"MAVLink input"): the first whose HEARTBEAT is a vehicle's, or the (sysid, compid) given as
``source`` (compid 0: the first vehicle heartbeat of that sysid). Messages of the mapped types from
any other system or component, and before the lock, are counted in ``stats['filtered']`` and give
no reading (a GCS, a second vehicle or a companion on the same link must not feed the LEDs).
On replay a corrupt record timestamp (a jump of over an hour not confirmed by the next message) is
replaced by the previous time and counted in ``stats['bad_time']``.
"""

from __future__ import annotations

import math
import os
import re
import stat
import time
from typing import Callable

from npulse.host.telemetry import Reading, readings

from .errors import BridgeError
from .pacing import ReplayPacer
from .schedule import Heartbeat

_SERIAL_BAUD = re.compile(r"^(?P<dev>(/dev/|COM)[^:,]+)[:,](?P<baud>\d+)$")
MAV_TYPE_GCS = 6
MAV_AUTOPILOT_INVALID = 8
BATCH = 500  # messages per poll at most
MAX_JUMP_S = 3600.0  # replay: a timestamp this far from the previous one is suspect


def is_log_file(url: str) -> bool:
    try:
        st = os.stat(url)
    except OSError:
        return False
    return stat.S_ISREG(st.st_mode)


def open_mavlink(url: str, baud: int | None = None, source_system: int = 255):
    """A pymavlink connection for ``url``; BridgeError when it cannot be opened."""
    from pymavlink import mavutil

    device, b = url, baud
    m = _SERIAL_BAUD.match(url)
    if m and not is_log_file(url):
        device, b = m["dev"], int(m["baud"])
    if device.lower().endswith((".tlog", ".mavlink")) and not is_log_file(device):
        raise BridgeError(f"MAVLink source {url!r}: no such log file")
    try:
        conn = mavutil.mavlink_connection(device, baud=b or 115200, source_system=source_system,
                                          robust_parsing=True, input=True)
    except Exception as exc:  # socket.error, serial.SerialException, OSError, ValueError
        raise BridgeError(f"cannot open MAVLink source {url!r}: {exc}") from None
    return conn


class MavlinkSource:
    """Polls a pymavlink connection; yields ``Reading``s and vehicle ``Heartbeat``s.

    Replay (a log file): stream time is the log's timestamps; unless ``fast``, messages are held
    back until their time has come on the wall clock (scaled by ``speed``). Live: stream time is
    the receive time. ``eof`` becomes true at the end of a log (never for live sources).
    """

    def __init__(self, conn, replay: bool, fast: bool = False, speed: float = 1.0,
                 clock: Callable[[], float] = time.monotonic, source: tuple[int, int] = (0, 0)):
        self.conn = conn
        self.replay = replay
        self.fast = fast
        self.speed = speed
        self.clock = clock
        self.eof = False
        self.held = None  # a replayed message not yet due
        self.pacer = ReplayPacer(speed, clock)
        self.last_time: float | None = None
        self.stats = {"messages": 0, "bad": 0, "mapped": 0, "readings": 0, "heartbeats": 0,
                      "other_heartbeats": 0, "nonfinite": 0, "bad_time": 0, "filtered": 0}
        self.want = (int(source[0]), int(source[1]) if source[0] else 0)
        self.lock: tuple[int, int] | None = self.want if all(self.want) else None
        self.stats["locked"] = list(self.lock) if self.lock else None
        self._jump: float | None = None

    @classmethod
    def open(cls, url: str, fast: bool = False, baud: int | None = None, speed: float = 1.0,
             source: tuple[int, int] = (0, 0)):
        """A source for ``url``. A log file is told by its bytes (``autopilot.sniff``): a MAVLink
        telemetry log is read here, an ArduPilot dataflash (.BIN) or PX4 ULog (.ulg) by
        ``autopilot.AutopilotLogSource``; any other file is refused with LogFormatError."""
        replay = is_log_file(url)
        if replay:
            from .autopilot import AutopilotLogSource, sniff

            kind = sniff(url)
            if kind != "mavlink":
                return AutopilotLogSource(url, kind, fast, speed)
        return cls(open_mavlink(url, baud), replay, fast, speed, source=source)

    @property
    def receive_errors(self) -> int:
        mav = getattr(self.conn, "mav", None)
        return int(getattr(mav, "total_receive_errors", 0) or 0)

    def poll(self, timeout: float = 0.05) -> list[Reading | Heartbeat]:
        """Inputs available now (waits up to ``timeout`` for the first live one)."""
        out: list = []
        if self.eof:
            return out
        if self.replay:
            return self._poll_replay(timeout)
        msg = self._recv(blocking=True, timeout=timeout)
        n = 0
        while msg is not None:
            out += self._convert(msg)
            n += 1
            if n >= BATCH:
                break
            msg = self._recv(blocking=False)
        return out

    def _recv(self, blocking: bool, timeout: float | None = None):
        try:
            msg = self.conn.recv_match(blocking=True, timeout=timeout) if blocking else self.conn.recv_msg()
        except (OSError, ValueError) as exc:
            # a live device that went away; pymavlink reconnects udp/tcp itself
            raise BridgeError(f"MAVLink source failed: {exc}") from None
        if msg is not None and msg.get_type() != "BAD_DATA":
            self._stream_time(msg)
        return msg

    def _poll_replay(self, timeout: float) -> list:
        out: list = []
        deadline = self.clock() + timeout
        for _ in range(BATCH):
            msg = self.held if self.held is not None else self._recv(blocking=False)
            self.held = None
            if msg is None:
                self.eof = True
                break
            if not self.fast and msg.get_type() != "BAD_DATA":
                if not self.pacer.wait(float(getattr(msg, "_timestamp", 0.0) or 0.0), deadline):
                    self.held = msg
                    break
            out += self._convert(msg)
        return out

    def _convert(self, msg) -> list:
        mtype = msg.get_type()
        if mtype == "BAD_DATA":
            self.stats["bad"] += 1
            return []
        self.stats["messages"] += 1
        t = float(getattr(msg, "_timestamp", 0.0) or 0.0)
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if mtype == "HEARTBEAT":
            if getattr(msg, "type", None) == MAV_TYPE_GCS or getattr(msg, "autopilot", None) == MAV_AUTOPILOT_INVALID:
                self.stats["other_heartbeats"] += 1
                return []
            if self.lock is None and self.want[0] in (0, src[0]) and self.want[1] in (0, src[1]):
                self.lock = src
                self.stats["locked"] = list(src)
            if src != self.lock:
                self.stats["filtered"] += 1  # another vehicle's (or component's) autopilot heartbeat
                return []
            self.stats["heartbeats"] += 1
            return [Heartbeat(t)]
        rs = list(readings(msg))
        if rs and src != self.lock:
            self.stats["filtered"] += 1
            return []
        if rs:
            self.stats["mapped"] += 1
        ok = [r for r in rs if math.isfinite(r.value)]
        self.stats["nonfinite"] += len(rs) - len(ok)
        self.stats["readings"] += len(ok)
        return ok

    def _stream_time(self, msg) -> float:
        """The message time; on replay a timestamp that jumps by more than MAX_JUMP_S from the last
        one (a corrupt tlog record) is replaced by the last time and counted, unless the next
        message confirms the jump (a real gap in the recording)."""
        t = float(getattr(msg, "_timestamp", 0.0) or 0.0)
        if self.replay and self.last_time is not None and abs(t - self.last_time) > MAX_JUMP_S:
            if self._jump is not None and abs(t - self._jump) <= MAX_JUMP_S:
                self._jump = None  # confirmed: a gap in the recording
            else:
                self._jump = t
                self.stats["bad_time"] += 1
                t = self.last_time
                try:
                    msg._timestamp = t
                except AttributeError:  # pragma: no cover
                    pass
        else:
            self._jump = None
        self.last_time = t if self.last_time is None else max(self.last_time, t)
        return t

    def close(self) -> None:
        try:
            self.conn.close()
        except Exception:  # pragma: no cover - closing a dead socket
            pass
