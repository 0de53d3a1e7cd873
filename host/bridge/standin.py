"""A Python stand-in for the transmitter's host link (SPEC.md, Sect. 6), for tests and demos
without hardware: it answers frames on a serial port or a pseudo-terminal and turns the accepted
commands into ``Transmission``s (``.accepted``, ``.timeline()``).

Behaviour (where the spec leaves it open, the choice is marked **decision**; the firmware should
match or the spec should say otherwise):

- Every frame with a valid CRC gets an ``ACK {type, seq, result}``; ``QUERY_STATUS`` gets
  ``STATUS`` first. Frames with a bad COBS block, a bad CRC, under 4 or over 64 bytes get no reply
  (the sender cannot be named) and count in ``frames_rejected``; so do frames with a valid CRC but
  an unknown type (ACK result 4) or a body of the wrong length (ACK result 1). ``frames_ok``
  counts the frames that decoded, whatever their result.
- BAD_VALUE (2): SET_MODE mode not 1..3 (or a mode the codebook cannot send) or scheme not 0..2;
  SEND_PREDEFINED mode not 1/2, mode 1 with count != 1, mode 2 with count not 1..P, an index that
  is not a ``message`` symbol; SEND_VALUE1/3 with an unknown sensor or axis code, a NaN/inf
  SEND_VALUE1 value, an inf SEND_VALUE3 component or three NaN ones (a NaN component is
  "unavailable": its LED stays dark, SPEC Sect. 3); SET_MAVLINK_SOURCE with sysid 0, compid != 0;
  SET_AUTH_KEY when the codebook has no link.auth (otherwise the key is stored, ``auth_key``; the
  stand-in's timeline is not signed);
  SET_TIMING that is not a valid link (t_on >= t_p, B < 1, G <= B, G_T <= G, R < 1); SEND_SYMBOLS
  with an empty or out-of-range LED mask or symbol index. Values beyond float5's range saturate.
- BUSY (3): ``queue_max`` (default 4) transmissions are waiting or being sent. A transmission
  takes its timeline length (all copies plus G_T) times ``time_scale`` of clock time.
- (decision) SET_MODE with mode 3 queues the LED-ID transmission (mode 3 has no other command);
  modes 1 and 2 are stored and reported in STATUS (they select the firmware's own online scheme).
- (decision) A SEND_* command identical to the last accepted one (same type, seq and body) is a
  retry whose ACK was lost: it is ACKed OK again but not sent twice (``duplicates``).
- STATUS: mode, scheme, ``fingerprint = int(cb.fingerprint, 16)``, frames_ok/rejected (mod 2^16),
  mavlink_ok = mavlink_bad = 0 and imu_ok = 0 (no MAVLink input, no IMU), queue, uptime_ms,
  transmissions (finished, mod 2^16); the MAVLink counters 0, fc_sysid/fc_compid 0 (not locked),
  fc_link 0 (unknown). SET_MAVLINK_SOURCE is stored (``mavlink_source``), nothing else.

Run ``python -m npulse.host.bridge.standin --link /tmp/npulse-tx`` to serve a pty whose slave path
is symlinked at ``--link`` (for ``npulse bridge --serial /tmp/npulse-tx``).
"""

from __future__ import annotations

import math
import os
import select
import threading
import time
from collections import deque
from dataclasses import dataclass, replace
from typing import Callable

from npulse.data import resolve
from npulse.protocol import messages
from npulse.protocol.codebook import Codebook, Link
from npulse.protocol.errors import EncodeError, NpulseError
from npulse.protocol.hostlink import (MAX_PAYLOAD, Cmd, FrameError, Result, SCHEME_CODES, cobs_decode,
                                      crc16, decode_payload, encode_frame)
from npulse.protocol.messages import Transmission
from npulse.protocol.timeline import Timeline, build_timeline

COMMANDS = {Cmd.SET_MODE, Cmd.SEND_PREDEFINED, Cmd.SEND_VALUE1, Cmd.SEND_VALUE3, Cmd.SET_TIMING, Cmd.QUERY_STATUS,
            Cmd.SEND_SYMBOLS, Cmd.SET_MAVLINK_SOURCE, Cmd.SET_AUTH_KEY}
SCHEMES = {v: k for k, v in SCHEME_CODES.items()}
_SENDS = {Cmd.SEND_PREDEFINED, Cmd.SEND_VALUE1, Cmd.SEND_VALUE3, Cmd.SEND_SYMBOLS}


class _BadValue(Exception):
    pass


@dataclass(frozen=True)
class Accepted:
    """One accepted command that makes LEDs blink."""

    time: float  # clock time it was accepted
    start_us: int  # when it starts on the stand-in's LED timeline (µs after the first one was accepted)
    kind: Cmd
    seq: int
    body: dict
    transmission: Transmission
    scheme: str
    link: Link


class StandIn:
    def __init__(self, codebook: Codebook, clock: Callable[[], float] = time.monotonic, queue_max: int = 4,
                 time_scale: float = 1.0):
        self.cb = codebook
        self.clock = clock
        self.queue_max = queue_max
        self.time_scale = time_scale
        self.t_start = clock()
        self.link = codebook.link
        self.mode = 2
        self.auth_key: bytes | None = None  # SET_AUTH_KEY (codebooks with link.auth)
        self.mavlink_source = (0, 0)  # SET_MAVLINK_SOURCE (sysid, compid); 0, 0: automatic
        self.scheme = "dynamic"
        self.online_period_ms = 3000
        self.frames_ok = 0
        self.frames_rejected = 0
        self.duplicates = 0
        self.transmissions = 0
        self.results: dict[str, int] = {}
        self.errors: list[str] = []
        self.accepted: list[Accepted] = []
        self.ends: deque[float] = deque()  # clock time at which each queued transmission is done
        self.buf = bytearray()
        self._last_send: tuple | None = None
        self._t_first: float | None = None
        self.lock = threading.Lock()

    # -- bytes in, bytes out ---------------------------------------------------------------
    def feed(self, data: bytes) -> bytes:
        """Process received bytes; returns the reply bytes to write back."""
        out = bytearray()
        with self.lock:
            self.buf += data
            while True:
                i = self.buf.find(0)
                if i < 0:
                    if len(self.buf) > 2 * MAX_PAYLOAD:
                        self._reject("no frame delimiter within the longest frame")
                        self.buf.clear()
                    break
                raw = bytes(self.buf[:i])
                del self.buf[: i + 1]
                if raw:
                    out += self._frame(raw)
        return bytes(out)

    def _reject(self, why: str) -> None:
        self.frames_rejected += 1
        self.errors = (self.errors + [why])[-16:]

    def _ack(self, kind: int, seq: int, result: int) -> bytes:
        name = Result(result).name
        self.results[name] = self.results.get(name, 0) + 1
        return encode_frame(Cmd.ACK, seq, type=kind, seq=seq, result=result)

    def _frame(self, raw: bytes) -> bytes:
        try:
            payload = cobs_decode(raw)
        except FrameError as exc:
            self._reject(str(exc))
            return b""
        if not 4 <= len(payload) <= MAX_PAYLOAD:
            self._reject(f"frame of {len(payload)} bytes")
            return b""
        data = payload[:-2]
        if crc16(data) != int.from_bytes(payload[-2:], "little"):
            self._reject("CRC mismatch")
            return b""
        kind, seq = data[0], data[1]
        if kind not in {int(c) for c in COMMANDS}:
            self._reject(f"unknown command type {kind:#04x}")
            return self._ack(kind, seq, Result.UNKNOWN_COMMAND)
        try:
            frame = decode_payload(raw)
        except FrameError as exc:
            self._reject(str(exc))
            return self._ack(kind, seq, Result.BAD_LENGTH)
        self.frames_ok += 1
        cmd = Cmd(kind)
        now = self.clock()
        self._advance(now)
        key = (kind, seq, data[2:])
        if cmd in _SENDS and key == self._last_send:
            self.duplicates += 1
            return self._ack(kind, seq, Result.OK)
        extra = b""
        try:
            result = self._execute(cmd, seq, frame.body, now)
        except _BadValue as exc:
            self.errors = (self.errors + [f"{cmd.name}: {exc}"])[-16:]
            result = Result.BAD_VALUE
        if cmd == Cmd.QUERY_STATUS:
            extra = encode_frame(Cmd.STATUS, seq, **self.status_fields(now))
        if cmd in _SENDS and result == Result.OK:
            self._last_send = key
        return extra + self._ack(kind, seq, result)

    # -- commands --------------------------------------------------------------------------
    def _execute(self, cmd: Cmd, seq: int, body: dict, now: float) -> Result:
        cb = self.cb
        if cmd == Cmd.QUERY_STATUS:
            return Result.OK
        if cmd == Cmd.SET_MODE:
            if body["mode"] not in (1, 2, 3) or body["scheme"] not in SCHEMES:
                raise _BadValue(f"mode {body['mode']} scheme {body['scheme']}")
            if cb.missing_for_mode(body["mode"]):
                raise _BadValue(f"codebook cannot send mode {body['mode']}")
            if body["mode"] == 3:
                return self._queue(cmd, seq, body, messages.mode3_ids(cb), now, SCHEMES[body["scheme"]])
            self.mode, self.scheme = body["mode"], SCHEMES[body["scheme"]]
            return Result.OK
        if cmd == Cmd.SET_AUTH_KEY:  # stored only; the stand-in's timeline is not signed
            if cb.link.auth is None:
                raise _BadValue("the codebook has no link.auth")
            self.auth_key = bytes(body["key"])
            return Result.OK
        if cmd == Cmd.SET_MAVLINK_SOURCE:
            if body["sysid"] == 0 and body["compid"] != 0:
                raise _BadValue(f"compid {body['compid']} without a sysid")
            self.mavlink_source = (body["sysid"], body["compid"])
            return Result.OK
        if cmd == Cmd.SET_TIMING:
            try:
                link = replace(self.link, pulse_period_us=body["pulse_period_us"], pulse_on_us=body["pulse_on_us"],
                               symbol_off_periods=body["symbol_off_periods"],
                               message_gap_periods=body["message_gap_periods"],
                               transmission_gap_periods=body["transmission_gap_periods"],
                               redundancy=body["redundancy"])
            except TypeError as exc:  # pragma: no cover
                raise _BadValue(str(exc)) from None
            if not (0 < link.pulse_on_us < link.pulse_period_us and link.symbol_off_periods >= 1
                    and link.message_gap_periods > link.symbol_off_periods
                    and link.transmission_gap_periods > link.message_gap_periods and link.redundancy >= 1
                    and body["online_period_ms"] >= 1):
                raise _BadValue(f"not a valid link: {body}")
            self.link, self.online_period_ms = link, body["online_period_ms"]
            return Result.OK
        try:
            tr = self._transmission(cmd, body)
        except (EncodeError, IndexError, KeyError) as exc:
            raise _BadValue(str(exc)) from None
        return self._queue(cmd, seq, body, tr, now, self.scheme)

    def _symbol(self, index: int, kind: str | None = None):
        if not 0 <= index < len(self.cb.symbols):
            raise _BadValue(f"symbol index {index} out of range")
        s = self.cb.symbols[index]
        if kind is not None and s.kind != kind:
            raise _BadValue(f"symbol {s.name} is a {s.kind}, not a {kind}")
        return s

    def _code(self, table, code: int, what: str) -> str:
        for c, name in table:
            if c == code:
                return name
        raise _BadValue(f"unknown {what} code {code}")

    def _transmission(self, cmd: Cmd, body: dict) -> Transmission:
        cb = self.cb
        P = cb.link.leds
        if cmd == Cmd.SEND_PREDEFINED:
            mode, syms = body["mode"], list(body["symbols"])
            if mode not in (1, 2) or not syms or (mode == 1 and len(syms) != 1) or len(syms) > P:
                raise _BadValue(f"mode {mode} with {len(syms)} messages")
            texts = [self._symbol(i, "message").text for i in syms]
            return messages.offline(cb, texts, mode)
        if cmd in (Cmd.SEND_VALUE1, Cmd.SEND_VALUE3):
            sensor = self._code([(s.code, s.name) for s in cb.sensors], body["sensor"], "sensor")
            if cmd == Cmd.SEND_VALUE1:
                if not math.isfinite(body["value"]):
                    raise _BadValue(f"non-finite value {body['value']}")
                axis = self._code(cb.axes, body["axis"], "axis")
                return messages.mode1_value(cb, sensor, axis, body["value"], saturate=True)
            vals = {a: body[a] for a in ("x", "y", "z") if not math.isnan(body[a])}  # NaN: dark LED
            if not vals or not all(math.isfinite(v) for v in vals.values()):
                raise _BadValue(f"no value or a non-finite one in {body}")
            return messages.mode2_values(cb, sensor, vals, saturate=True)
        if cmd == Cmd.SEND_SYMBOLS:
            mask, syms = body["led_mask"], list(body["symbols"])
            if not syms or mask == 0 or mask >> P:
                raise _BadValue(f"LED mask {mask:#x} with {len(syms)} symbols")
            names = tuple(self._symbol(i).name for i in syms)
            return Transmission(tuple(names if mask >> k & 1 else () for k in range(P)), None, None, " ".join(names))
        raise _BadValue(f"{cmd.name} is not a send command")  # pragma: no cover

    def _advance(self, now: float) -> None:
        while self.ends and self.ends[0] <= now:
            self.ends.popleft()
            self.transmissions += 1

    def _queue(self, cmd: Cmd, seq: int, body: dict, tr: Transmission, now: float, scheme: str) -> Result:
        if len(self.ends) >= self.queue_max:
            return Result.BUSY
        cb = replace(self.cb, link=self.link)
        try:
            dur_us = build_timeline(cb, [tr], scheme).end_us
        except NpulseError as exc:
            raise _BadValue(str(exc)) from None
        if self._t_first is None:
            self._t_first = now
        start_us = int(round((now - self._t_first) * 1e6 / self.time_scale)) if self.time_scale > 0 else 0
        tr = replace(tr, start_us=start_us)
        begin = max(now, self.ends[-1]) if self.ends else now
        self.ends.append(begin + dur_us * 1e-6 * self.time_scale)
        self.accepted.append(Accepted(now, start_us, cmd, seq, dict(body), tr, scheme, self.link))
        return Result.OK

    # -- state -----------------------------------------------------------------------------
    def status_fields(self, now: float | None = None) -> dict:
        now = self.clock() if now is None else now
        self._advance(now)
        return dict(mode=self.mode, scheme=SCHEME_CODES[self.scheme], fingerprint=int(self.cb.fingerprint, 16),
                    frames_ok=self.frames_ok & 0xFFFF, frames_rejected=self.frames_rejected & 0xFFFF, mavlink_ok=0,
                    mavlink_bad=0, queue=min(255, len(self.ends)), imu_ok=0,
                    uptime_ms=int((now - self.t_start) * 1000) & 0xFFFFFFFF, transmissions=self.transmissions & 0xFFFF,
                    mav_unknown=0, mav_bad_crc=0, mav_garbage=0, mav_overrun=0, mav_filtered=0, fc_stale=0,
                    fc_sysid=0, fc_compid=0, fc_link=0,
                    imu_addr=0, late_aborts=0, mag_overflows=0)

    def timeline(self) -> Timeline:
        """The LED timeline of everything accepted (with the last timing and scheme)."""
        with self.lock:
            trs = [a.transmission for a in self.accepted]
            cb = replace(self.cb, link=self.link)
            return build_timeline(cb, trs, self.scheme)

    # -- serving ---------------------------------------------------------------------------
    def serve_fd(self, fd: int, stop: threading.Event, poll_s: float = 0.005) -> str:
        """Answer on a file descriptor (a pty master) until ``stop`` or the fd fails."""
        while not stop.is_set():
            try:
                r, _, _ = select.select([fd], [], [], poll_s)
                if not r:
                    continue
                data = os.read(fd, 4096)
            except (OSError, ValueError):
                return "closed"
            if not data:
                return "closed"
            reply = self.feed(data)
            if reply:
                try:
                    os.write(fd, reply)
                except OSError:
                    return "closed"
        return "stopped"

    def serve_serial(self, port, stop: threading.Event) -> str:
        """Answer on an open pyserial port until ``stop`` or the port fails."""
        while not stop.is_set():
            try:
                data = port.read(port.in_waiting or 1)
                if data:
                    reply = self.feed(data)
                    if reply:
                        port.write(reply)
                        port.flush()
            except Exception:
                return "closed"
        return "stopped"


class PtyTransmitter:
    """A pseudo-terminal answered by a StandIn in a thread. ``path`` is the slave device (or
    ``link``, a symlink to it, replaced atomically so a new pty can reappear at the same path)."""

    def __init__(self, standin: StandIn, link: str | None = None):
        import tty

        self.standin = standin
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        self.slave_path = os.ttyname(self.slave)
        self.link = link
        if link is not None:
            tmp = f"{link}.tmp{os.getpid()}"
            if os.path.lexists(tmp):
                os.unlink(tmp)
            os.symlink(self.slave_path, tmp)
            os.replace(tmp, link)
        self.path = link or self.slave_path
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, name="npulse-standin", daemon=True)
        self.result: str | None = None
        self.thread.start()

    def _run(self) -> None:
        self.result = self.standin.serve_fd(self.master, self.stop)

    def close(self, unlink: bool = False) -> None:
        """Stop serving and close both ends: the port vanishes (a reader gets EIO)."""
        self.stop.set()
        self.thread.join(timeout=2)
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass
        if unlink and self.link and os.path.islink(self.link):
            os.unlink(self.link)

    def __enter__(self) -> "PtyTransmitter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def main(argv: list[str] | None = None) -> int:
    import argparse

    from npulse.protocol.codebook import load_codebook
    from npulse.protocol.generated import Paper90Codec

    p = argparse.ArgumentParser(prog="python -m npulse.host.bridge.standin",
                                description="Serve the npulse host link on a pty (a transmitter stand-in).")
    p.add_argument("--codebook", metavar="FILE", help="codebook YAML (default: paper-90)")
    p.add_argument("--link", metavar="PATH", help="symlink the pty's slave device here")
    p.add_argument("--timeline", metavar="CSV", help="on exit, write the LED timeline of what was accepted")
    p.add_argument("--queue", type=int, default=4, help="transmissions it holds before answering BUSY")
    args = p.parse_args(argv)
    cb = load_codebook(resolve("codebook", args.codebook)) if args.codebook else Paper90Codec.codebook()
    from .signals import stop_on_signals

    with stop_on_signals():
        return _serve(cb, args)


def _serve(cb, args) -> int:
    s = StandIn(cb, queue_max=args.queue)
    pty = PtyTransmitter(s, args.link)
    print(f"npulse stand-in transmitter ({cb.name}, {cb.fingerprint}) on {pty.path}", flush=True)
    n = 0
    try:
        while pty.thread.is_alive():
            time.sleep(0.2)
            while n < len(s.accepted):
                a = s.accepted[n]
                n += 1
                print(f"  accepted {a.kind.name} seq {a.seq}: {a.transmission.label}", flush=True)
    except KeyboardInterrupt:
        pass
    finally:
        pty.close(unlink=True)
        if args.timeline:
            s.timeline().to_csv(args.timeline)
    print(f"frames ok {s.frames_ok}, rejected {s.frames_rejected}, accepted {len(s.accepted)}, "
          f"duplicates {s.duplicates}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
