"""The emulated transmitter firmware on a pseudo-terminal, for the bridge tests: the simavr harness
(``build/sim/npulse_harness --uart0-pty PATH``, paced to the wall clock) answers the host link on
PATH as the board does on its USB serial port. No fixtures here: plain helpers.

The build and toolchain checks are the firmware tests' own (``tests/firmware/fwsim.py``).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
_FW_TESTS = ROOT / "tests" / "firmware"
if str(_FW_TESTS) not in sys.path:
    sys.path.insert(0, str(_FW_TESTS))

import fwsim  # noqa: E402  (tests/firmware/fwsim.py: toolchain_missing, make, script_bytes, ...)

from npulse.host.fwemu import read_harness_edges  # noqa: E402
from npulse.protocol.hostlink import Cmd, FrameReader, encode_frame  # noqa: E402


def unavailable() -> str | None:
    """Why the emulated firmware cannot run here (None: it can)."""
    why = fwsim.toolchain_missing()
    if why is not None:
        return f"AVR toolchain: {why}"
    if not hasattr(os, "openpty") or sys.platform == "win32":
        return "no pseudo-terminals on this platform"
    return None


def build() -> None:
    fwsim.make("firmware", "simavr-harness")


class FirmwarePty:
    """The harness running the firmware ELF with UART0 on a pty symlinked at ``link``.

    ``stop()`` sends SIGTERM (the harness then writes its edge CSV) and returns the per-LED edge
    times in µs since the emulated boot (float, from exact cycles)."""

    def __init__(self, workdir: Path, link: str | os.PathLike, time_us: int = 120_000_000,
                 eeprom: bytes | None = None, extra: list[str] | None = None, start_timeout: float = 10.0):
        self.workdir = Path(workdir)
        self.link = str(link)
        self.csv = self.workdir / "fw_edges.csv"
        self.stderr_path = self.workdir / "harness.stderr"
        args = [str(fwsim.HARNESS), str(fwsim.ELF), "--time-us", str(time_us), "--uart0-pty", self.link,
                "--csv", str(self.csv), "--cycles"]
        if eeprom is not None:
            (self.workdir / "eeprom.bin").write_bytes(eeprom)
            args += ["--eeprom", str(self.workdir / "eeprom.bin")]
        args += extra or []
        self._err = open(self.stderr_path, "w")
        self.proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=self._err)
        self.stderr = ""
        self.t_start = time.monotonic()
        end = self.t_start + start_timeout
        while not os.path.islink(self.link):
            if self.proc.poll() is not None or time.monotonic() > end:
                self.kill()
                raise AssertionError(f"harness did not create {self.link}:\n{self.stderr_path.read_text()}")
            time.sleep(0.01)

    @property
    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self, timeout: float = 10.0, leds: int = 4) -> list[np.ndarray]:
        """SIGTERM, wait, parse the CSV."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        try:
            rc = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.kill()
            raise AssertionError("harness did not stop within %.0f s of SIGTERM" % timeout)
        finally:
            self._err.close()
        self.stderr = self.stderr_path.read_text()
        if rc != 0:
            raise AssertionError(f"harness failed ({rc}):\n{self.stderr}")
        return read_harness_edges(self.csv, leds)

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=5)
        if not self._err.closed:
            self._err.close()


class HostPort:
    """A plain pyserial client of the host link (for what the bridge does not send: garbage)."""

    def __init__(self, path: str, baud: int = 115200):
        import serial

        self.port = serial.serial_for_url(path, baudrate=baud, timeout=0)
        self.reader = FrameReader()
        self.frames: list = []

    def write(self, data: bytes) -> None:
        self.port.write(data)
        self.port.flush()

    def collect(self, pred, timeout: float = 3.0) -> bool:
        """Read replies into ``frames`` until ``pred(frames)`` or ``timeout``."""
        end = time.monotonic() + timeout
        while True:
            data = self.port.read(4096)
            if data:
                self.frames += self.reader.feed(data)
            if pred(self.frames):
                return True
            if time.monotonic() > end:
                return False
            time.sleep(0.002)

    def command(self, kind: Cmd, seq: int, timeout: float = 3.0, **fields):
        """Send one command; (its STATUS or None, its ACK). Raises on a timeout."""
        n0 = len(self.frames)
        self.write(encode_frame(kind, seq, **fields))

        def acked(fr):
            return any(f.type == Cmd.ACK and f.seq == seq and f.body["type"] == int(kind) for f in fr[n0:])

        if not self.collect(acked, timeout):
            raise AssertionError(f"no ACK for {kind.name} seq {seq} within {timeout} s (got {self.frames[n0:]})")
        new = self.frames[n0:]
        ack = next(f for f in new if f.type == Cmd.ACK and f.seq == seq)
        status = next((f for f in new if f.type == Cmd.STATUS and f.seq == seq), None)
        return status, ack

    def status(self, seq: int) -> dict:
        st, ack = self.command(Cmd.QUERY_STATUS, seq)
        assert st is not None and ack.body["result"] == 0, (st, ack)
        return st.body

    def close(self) -> None:
        try:
            self.port.close()
        except Exception:
            pass
