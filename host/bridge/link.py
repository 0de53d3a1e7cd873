"""The host-link client: commands to the transmitter over a serial port (SPEC.md, Sect. 6).

``LinkSender`` is a non-blocking state machine driven by ``pump()``, so the caller keeps reading
MAVLink while the port is gone. One command is in flight at a time; it is done when its ACK
(same type and seq) arrives.

Policies (documented bounds):

- ACK timeout ``ack_timeout_s`` (default 0.5 s); a command is resent at most ``retries`` times
  (default 3, same seq; the stand-in re-ACKs a duplicate without sending it twice), then dropped
  and counted (``dropped_timeout``).
- NAK (result 1 bad length, 2 bad value, 4 unknown command): not retried (it would fail the same
  way); counted by result (``nak``) and dropped.
- BUSY (result 3, the transmitter's queue is full): resent every ``busy_delay_s`` (default
  0.25 s) up to ``busy_retries`` times (default 24, 6 s), then dropped (``dropped_busy``).
- After an open nothing is sent for ``settle_s`` (CLI default 2 s: an Arduino resets when its USB
  serial port is opened and needs that long to boot; 0 for a pty).
- Port gone (open fails, or a read/write raises): closed, then reopened with exponential backoff
  from ``backoff_min_s`` (0.1 s) doubling to ``backoff_max_s`` (5 s); the backoff resets at the
  first ACK after a reopen. After every (re)open the handshake is sent first: QUERY_STATUS (the
  STATUS fingerprint is checked against the codebook), SET_MODE, SET_TIMING. A command that was
  in flight when the port went away is resent after the reopen.
- Queue bound: at most ``queue_max`` (default 8) commands wait, whether the port is up or not.
  When a new one arrives at a full queue the oldest *telemetry value* command is dropped (counted
  ``dropped_queue_full``); event messages (predefined) are kept ahead of values, and only a queue
  full of events drops its oldest event. So the newest values and every recent event survive an
  outage of any length, in bounded memory.
"""

from __future__ import annotations

import time
from collections import Counter, deque
from dataclasses import dataclass
from typing import Callable

from npulse.protocol.codebook import Codebook
from npulse.protocol.hostlink import Cmd, FrameReader, Result, SCHEME_CODES, encode_frame, firmware_timing_problem

from .errors import LinkError

PRIO_HANDSHAKE, PRIO_EVENT, PRIO_VALUE = 0, 1, 2


@dataclass
class Command:
    kind: Cmd
    fields: dict
    label: str = ""
    priority: int = PRIO_VALUE
    payload: object = None  # what the caller wants back (the Planned slot)
    seq: int | None = None
    attempts: int = 0  # sends so far
    timeouts: int = 0
    busy: int = 0


@dataclass
class Delivery:
    """A finished command: ``result`` is the ACK result, or 'timeout' / 'busy' / 'queue_full'."""

    command: Command
    result: int | str
    time: float


def _timing_reason(c: Command, result) -> str:
    """For a SET_TIMING the firmware answered BAD_VALUE: why, by the firmware's rule
    (``firmware_timing_problem``: its edge grid and 16-bit countdown), as ``": reason"``; else ``""``."""
    if c.kind != Cmd.SET_TIMING or result != Result.BAD_VALUE:
        return ""
    f = c.fields
    why = firmware_timing_problem(f["pulse_period_us"], f["pulse_on_us"], f.get("symbol_off_periods"),
                                  f.get("message_gap_periods"))
    return f": {why}" if why else ""


def open_serial(url: str, baud: int = 115200):
    """pyserial port for a device path or a pyserial URL (``loop://``, ``socket://``), non-blocking."""
    import serial

    return serial.serial_for_url(url, baudrate=baud, timeout=0, write_timeout=1.0)


@dataclass
class LinkSender:
    port_url: str
    codebook: Codebook
    mode: int = 1
    scheme: str = "dynamic"
    period_s: float = 3.0
    baud: int = 115200
    queue_max: int = 8
    ack_timeout_s: float = 0.5
    retries: int = 3
    busy_delay_s: float = 0.25
    busy_retries: int = 24
    backoff_min_s: float = 0.1
    backoff_max_s: float = 5.0
    set_timing: bool = True
    settle_s: float = 0.0  # after an open, wait this long before sending (boards that reset on open)
    open_port: Callable[[str, int], object] | None = None
    clock: Callable[[], float] = time.monotonic
    on_warning: Callable[[str], None] | None = None
    on_delivery: Callable[[Delivery], None] | None = None

    def __post_init__(self) -> None:
        if self.scheme not in SCHEME_CODES:
            raise LinkError(f"the host link has no scheme {self.scheme!r} ({', '.join(SCHEME_CODES)})")
        if self.queue_max < 1:
            raise LinkError("queue_max must be >= 1")
        self.port = None
        self.reader = FrameReader()
        self.control: deque[Command] = deque()
        self.queue: deque[Command] = deque()
        self.inflight: Command | None = None
        self.deadline = 0.0
        self.resend_at: float | None = None
        self.seq = 0
        self.next_open = 0.0
        self.ready_at = 0.0
        self.backoff = self.backoff_min_s
        self.ever_opened = False
        self.last_status: dict | None = None
        self.deliveries: list[Delivery] = []
        self.stats = Counter({k: 0 for k in (
            "submitted", "frames_sent", "acked", "nak", "timeouts", "resends", "busy", "dropped_queue_full",
            "dropped_timeout", "dropped_busy", "dropped_nak", "opens", "open_failures", "port_errors",
            "rx_frames", "rx_rejected", "unexpected", "status", "fingerprint_mismatch")})
        self.nak_results: Counter = Counter()

    # -- public ----------------------------------------------------------------------------
    @property
    def connected(self) -> bool:
        return self.port is not None

    @property
    def idle(self) -> bool:
        return self.inflight is None and not self.queue and not self.control

    @property
    def full(self) -> bool:
        return len(self.queue) >= self.queue_max

    def submit(self, kind: Cmd, fields: dict, label: str = "", priority: int = PRIO_VALUE, payload=None) -> None:
        """Queue a command (drop policy: see the module docstring)."""
        self.stats["submitted"] += 1
        cmd = Command(kind, dict(fields), label, priority, payload)
        if len(self.queue) >= self.queue_max:
            victims = [c for c in list(self.queue) + [cmd] if c.priority == PRIO_VALUE]
            victim = victims[0] if victims else self.queue[0]
            self.stats["dropped_queue_full"] += 1
            self._deliver(victim, "queue_full")
            if victim is cmd:
                return
            self.queue.remove(victim)
        # events go ahead of waiting values, behind earlier events
        if priority < PRIO_VALUE:
            i = next((k for k, c in enumerate(self.queue) if c.priority > priority), len(self.queue))
            self.queue.insert(i, cmd)
        else:
            self.queue.append(cmd)

    def pump(self, now: float | None = None) -> None:
        """Make progress without blocking: (re)open, read replies, time out, send the next."""
        now = self.clock() if now is None else now
        if self.port is None:
            if now < self.next_open:
                return
            self._open(now)
            if self.port is None:
                return
        if not self._read(now):
            return
        if now < self.ready_at:
            return
        if self.inflight is not None:
            if self.resend_at is not None:
                if now >= self.resend_at:
                    self.resend_at = None
                    self._send(self.inflight, now)
            elif now >= self.deadline:
                self.stats["timeouts"] += 1
                self.inflight.timeouts += 1
                if self.inflight.timeouts <= self.retries:
                    self._send(self.inflight, now, resend=True)
                else:
                    self.stats["dropped_timeout"] += 1
                    self._finish(self.inflight, "timeout", now)
        if self.inflight is None and self.port is not None:
            nxt = self.control.popleft() if self.control else (self.queue.popleft() if self.queue else None)
            if nxt is not None:
                self.inflight = nxt
                self._send(nxt, now)

    def drain(self, timeout_s: float, sleep: Callable[[float], None] = time.sleep) -> bool:
        """Pump until every queued command is done or ``timeout_s`` passed; True if idle."""
        end = self.clock() + timeout_s
        while not self.idle and self.clock() < end:
            self.pump()
            sleep(0.002)
        return self.idle

    def close(self) -> None:
        self._close_port()

    def summary(self) -> dict:
        d = dict(self.stats)
        d["queued"] = len(self.queue) + int(self.inflight is not None and self.inflight.priority != PRIO_HANDSHAKE)
        if self.nak_results:
            d["nak_results"] = {Result(k).name if k in Result._value2member_map_ else str(k): v
                                for k, v in self.nak_results.items()}
        if self.last_status is not None:
            d["transmitter"] = dict(self.last_status)
        return d

    # -- internals -------------------------------------------------------------------------
    def _handshake(self) -> list[Command]:
        L = self.codebook.link
        cmds = [Command(Cmd.QUERY_STATUS, {}, "query status", PRIO_HANDSHAKE),
                Command(Cmd.SET_MODE, dict(mode=self.mode, scheme=SCHEME_CODES[self.scheme]),
                        f"set mode {self.mode} {self.scheme}", PRIO_HANDSHAKE)]
        if self.set_timing:
            cmds.append(Command(Cmd.SET_TIMING, dict(
                pulse_period_us=L.pulse_period_us, pulse_on_us=L.pulse_on_us, symbol_off_periods=L.symbol_off_periods,
                message_gap_periods=L.message_gap_periods, transmission_gap_periods=L.transmission_gap_periods,
                redundancy=L.redundancy, online_period_ms=max(1, min(0xFFFF, int(round(self.period_s * 1000))))),
                "set timing", PRIO_HANDSHAKE))
        return cmds

    def _open(self, now: float) -> None:
        opener = self.open_port or open_serial
        try:
            self.port = opener(self.port_url, self.baud)
        except Exception as exc:  # serial.SerialException, OSError, FileNotFoundError
            self.stats["open_failures"] += 1
            if self.stats["open_failures"] == 1 and self.on_warning:
                self.on_warning(f"cannot open {self.port_url}: {exc}; retrying with backoff")
            self._schedule_reopen(now)
            return
        self.stats["opens"] += 1
        self.ready_at = now + self.settle_s
        if self.ever_opened and self.on_warning:
            self.on_warning(f"reopened {self.port_url}")
        self.ever_opened = True
        self.reader = FrameReader()
        self.control = deque(self._handshake())
        if self.inflight is not None and self.inflight.priority == PRIO_HANDSHAKE:
            self.inflight = None
        if self.inflight is not None:  # resend what was in flight, after the handshake
            self.control.append(self.inflight)
            self.inflight = None
        self.resend_at = None

    def _schedule_reopen(self, now: float) -> None:
        self.next_open = now + self.backoff
        self.backoff = min(self.backoff * 2, self.backoff_max_s)

    def _close_port(self) -> None:
        if self.port is not None:
            try:
                self.port.close()
            except Exception:
                pass
        self.port = None

    def _lost(self, now: float, exc: BaseException) -> None:
        self.stats["port_errors"] += 1
        if self.on_warning:
            self.on_warning(f"serial port {self.port_url} lost ({exc}); reopening with backoff")
        self._close_port()
        self._schedule_reopen(now)

    def _read(self, now: float) -> bool:
        """Read and handle replies; False when the port was lost."""
        try:
            n = self.port.in_waiting
            data = self.port.read(n if n else 1)
        except Exception as exc:  # SerialException, OSError (EIO on a closed pty), TypeError on a dead fd
            self._lost(now, exc)
            return False
        if data:
            rej = self.reader.rejected
            frames = self.reader.feed(data)
            self.stats["rx_rejected"] += self.reader.rejected - rej
            for f in frames:
                self.stats["rx_frames"] += 1
                self._on_frame(f, now)
        return True

    def _on_frame(self, f, now: float) -> None:
        if f.type == Cmd.STATUS:
            self.stats["status"] += 1
            self.last_status = dict(f.body)
            want = int(self.codebook.fingerprint, 16)
            if f.body.get("fingerprint") != want:
                self.stats["fingerprint_mismatch"] += 1
                if self.on_warning:
                    self.on_warning(f"transmitter codebook fingerprint {f.body.get('fingerprint', 0):016x} differs "
                                    f"from {self.codebook.name} ({self.codebook.fingerprint}): symbols will not match")
            return
        if f.type != Cmd.ACK:
            self.stats["unexpected"] += 1
            return
        c = self.inflight
        if c is None or f.body["type"] != int(c.kind) or f.body["seq"] != c.seq:
            self.stats["unexpected"] += 1  # a late ACK of a command already timed out
            return
        self.backoff = self.backoff_min_s
        result = f.body["result"]
        if result == Result.OK:
            self.stats["acked"] += 1
            self._finish(c, result, now)
        elif result == Result.BUSY:
            self.stats["busy"] += 1
            c.busy += 1
            if c.busy > self.busy_retries:
                self.stats["dropped_busy"] += 1
                self._finish(c, "busy", now)
            else:
                self.resend_at = now + self.busy_delay_s
        else:
            self.stats["nak"] += 1
            self.stats["dropped_nak"] += 1
            self.nak_results[result] += 1
            if self.on_warning:
                name = Result(result).name if result in Result._value2member_map_ else str(result)
                self.on_warning(f"transmitter rejected {c.kind.name} ({c.label}): {name}{_timing_reason(c, result)}")
            self._finish(c, result, now)

    def _send(self, c: Command, now: float, resend: bool = False) -> None:
        if c.seq is None:
            c.seq = self.seq
            self.seq = (self.seq + 1) & 0xFF
        elif resend:
            self.stats["resends"] += 1
        c.attempts += 1
        wire = encode_frame(c.kind, c.seq, **c.fields)
        try:
            self.port.write(wire)
            self.port.flush()
        except Exception as exc:
            self._lost(now, exc)
            # keep the command: it is resent after the reopen
            self.inflight = c
            return
        self.stats["frames_sent"] += 1
        self.deadline = now + self.ack_timeout_s

    def _finish(self, c: Command, result, now: float) -> None:
        self.inflight = None
        self.resend_at = None
        self._deliver(c, result, now)

    def _deliver(self, c: Command, result, now: float | None = None) -> None:
        d = Delivery(c, result, self.clock() if now is None else now)
        if c.priority != PRIO_HANDSHAKE:
            self.deliveries.append(d)
            if len(self.deliveries) > 1024:
                del self.deliveries[:512]
        if self.on_delivery:
            self.on_delivery(d)
