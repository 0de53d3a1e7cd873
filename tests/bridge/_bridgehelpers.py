"""Shared helpers of the bridge / ground tests (no fixtures here: plain functions)."""

from __future__ import annotations

import argparse
import contextlib
import io
import socket
import sys
import time
from pathlib import Path

import numpy as np

from npulse.protocol.generated import Paper90Codec

ROOT = Path(__file__).resolve().parents[2]
TESTS = ROOT / "tests"
if str(TESTS) not in sys.path:
    sys.path.insert(0, str(TESTS))

MAVDATA = TESTS / "data" / "mavlink"
REAL_TLOG = MAVDATA / "ardusub_rov_real.tlog"
BATTERY_TLOG = MAVDATA / "battery_status_single.tlog"
PAPER90_YAML = ROOT / "codebooks" / "paper-90.yaml"
CB = Paper90Codec.codebook()
POSITIONS = [(400, 300), (480, 300), (400, 380), (470, 390)]


def parser() -> argparse.ArgumentParser:
    """A parser with just our two subcommands (the lead wires them into ``npulse``)."""
    from npulse.host.bridge import cli as bridge_cli
    from npulse.host.ground import cli as ground_cli

    p = argparse.ArgumentParser(prog="npulse")
    sub = p.add_subparsers(dest="command")
    bridge_cli.register(sub)
    ground_cli.register(sub)
    return p


def run_cli(argv: list[str]) -> tuple[int, str, str]:
    """Run ``npulse bridge|receive ...`` in-process: (exit code, stdout, stderr)."""
    args = parser().parse_args([str(a) for a in argv])
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = args.func(args)
    return rc, out.getvalue(), err.getvalue()


def free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def wait_until(pred, timeout: float = 5.0, step: float = 0.005, pump=None) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pump is not None:
            pump()
        if pred():
            return True
        time.sleep(step)
    return pred()


def render_events(edges, seed: int = 1) -> np.ndarray:
    from receiver_synth import render

    return render(edges, POSITIONS, seed=seed)


class FakeClock:
    def __init__(self, t: float = 0.0):
        self.t = t

    def __call__(self) -> float:
        return self.t

    def advance(self, dt: float) -> None:
        self.t += dt


class LoopbackPort:
    """A pyserial-like port whose writes are answered in-process by a StandIn (or nothing)."""

    def __init__(self, standin=None, drop_replies: int = 0):
        self.standin = standin
        self.rx = bytearray()
        self.written = bytearray()
        self.closed = False
        self.drop_replies = drop_replies
        self.fail = False

    @property
    def in_waiting(self) -> int:
        if self.fail:
            raise OSError(5, "Input/output error")
        return len(self.rx)

    def read(self, n: int = 1) -> bytes:
        if self.fail:
            raise OSError(5, "Input/output error")
        out = bytes(self.rx[:n])
        del self.rx[:n]
        return out

    def write(self, data: bytes) -> int:
        if self.fail:
            raise OSError(5, "Input/output error")
        self.written += data
        if self.standin is not None:
            reply = self.standin.feed(bytes(data))
            if self.drop_replies > 0:
                self.drop_replies -= 1
            else:
                self.rx += reply
        return len(data)

    def flush(self) -> None:
        pass

    def close(self) -> None:
        self.closed = True


class MavListener:
    """A UDP socket on 127.0.0.1 parsing MAVLink 1 and 2 with pymavlink's v2.0 common dialect
    (without touching mavutil's global dialect). ``port`` is bound before anything is sent."""

    def __init__(self):
        from pymavlink.dialects.v20 import common

        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.mav = common.MAVLink(None)
        self.mav.robust_parsing = True
        self.msgs: list = []
        self.peer = None

    def pump(self, idle_s: float = 0.5, total_s: float = 10.0) -> list:
        """Read until nothing came for ``idle_s`` after the first message (or ``total_s``)."""
        end = time.monotonic() + total_s
        last = None
        while time.monotonic() < end:
            try:
                data, self.peer = self.sock.recvfrom(65536)
            except socket.timeout:
                if last is not None and time.monotonic() - last > idle_s:
                    break
                continue
            last = time.monotonic()
            for m in self.mav.parse_buffer(data) or []:
                if m.get_type() != "BAD_DATA":
                    self.msgs.append(m)
        return self.msgs

    def close(self) -> None:
        self.sock.close()
