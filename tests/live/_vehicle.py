"""A pymavlink vehicle stand-in on UDP loopback that streams only what it is asked for.

It sends HEARTBEAT (quadrotor, ArduPilot) once a second to the bridge's port and answers:
``interval`` mode: COMMAND_LONG SET_MESSAGE_INTERVAL -> COMMAND_ACK ACCEPTED, then streams that
message at that interval; ``legacy`` mode: COMMAND_ACK UNSUPPORTED, and REQUEST_DATA_STREAM starts
the messages of that stream group (EXTRA1: ATTITUDE; RAW_SENSORS: RAW_IMU; EXTENDED_STATUS:
SYS_STATUS). Nothing is streamed unasked. Everything it received is kept in ``received``.
"""

from __future__ import annotations

import math
import socket
import threading
import time

from pymavlink.dialects.v20 import common

GROUPS = {10: ("ATTITUDE",), 1: ("RAW_IMU",), 2: ("SYS_STATUS",)}


class _Out:
    def __init__(self, sock, addr):
        self.sock, self.addr = sock, addr

    def write(self, b):
        self.sock.sendto(b, self.addr)


class Vehicle:
    def __init__(self, bridge_port: int, mode: str = "interval"):
        self.mode = mode
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.01)
        self.mav = common.MAVLink(_Out(self.sock, ("127.0.0.1", bridge_port)), srcSystem=1, srcComponent=1)
        self.mav.robust_parsing = True
        self.received: list = []
        self.streaming: dict[str, float] = {}  # message -> interval s
        self.sent: dict[str, int] = {}
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.stop.set()
        self.thread.join(5)
        self.sock.close()

    def _run(self):
        t0 = time.monotonic()
        next_hb = t0
        due: dict[str, float] = {}
        while not self.stop.is_set():
            now = time.monotonic()
            if now >= next_hb:
                self.mav.heartbeat_send(common.MAV_TYPE_QUADROTOR, common.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 4)
                next_hb = now + 1.0
            for name, iv in list(self.streaming.items()):
                if now >= due.get(name, 0):
                    self._emit(name, now - t0)
                    self.sent[name] = self.sent.get(name, 0) + 1
                    due[name] = now + iv
            try:
                data, _ = self.sock.recvfrom(65536)
            except socket.timeout:
                continue
            for m in self.mav.parse_buffer(data) or []:
                self._on(m)

    def _emit(self, name, t):
        ms = int(t * 1000)
        if name == "ATTITUDE":
            self.mav.attitude_send(ms, 0.1 * math.sin(t), 0.05, 1.0 + 0.01 * t, 0, 0, 0)
        elif name == "RAW_IMU":
            self.mav.raw_imu_send(ms * 1000, 10, 20, -1000, 1, 2, 3, 100, 200, 300)
        elif name == "SYS_STATUS":
            self.mav.sys_status_send(0, 0, 0, 0, 16200, 1000, 80, 0, 0, 0, 0, 0, 0)

    def _on(self, m):
        t = m.get_type()
        if t == "BAD_DATA":
            return
        self.received.append(m)
        if t == "COMMAND_LONG" and m.command == common.MAV_CMD_SET_MESSAGE_INTERVAL:
            if self.mode == "interval":
                name = common.mavlink_map[int(m.param1)].msgname
                self.streaming[name] = m.param2 / 1e6
                self.mav.command_ack_send(m.command, common.MAV_RESULT_ACCEPTED)
            else:
                self.mav.command_ack_send(m.command, common.MAV_RESULT_UNSUPPORTED)
        elif t == "REQUEST_DATA_STREAM" and self.mode == "legacy" and m.start_stop:
            for name in GROUPS.get(m.req_stream_id, ()):
                self.streaming[name] = 1.0 / max(1, m.req_message_rate)
