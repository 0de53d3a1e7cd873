"""The host link: framed binary commands from the host (USB serial) to the transmitter, and its
replies (SPEC.md, Sect. 6). Defined once here with construct; the firmware implements the same.

Frame on the wire: COBS(payload) followed by a 0x00 delimiter. payload = type (u8), seq (u8),
body, CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final xor) over type..body,
little-endian. A payload is at most MAX_PAYLOAD bytes. Every command gets an ACK with its type,
seq and a result code; QUERY_STATUS gets a STATUS frame as well.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

from construct import Array, Byte, Bytes, Const, Float32l, Int16ul, Int32ul, Int64ul, Struct, Switch, this
from construct import ConstructError

from .errors import NpulseError

MAX_PAYLOAD = 64


class FrameError(NpulseError):
    """A frame that cannot be decoded; ``offset`` is its byte offset in the stream when known."""

    def __init__(self, message: str, offset: int | None = None):
        self.offset = offset
        super().__init__(message if offset is None else f"byte {offset}: {message}")


class Cmd(IntEnum):
    SET_MODE = 0x01
    SEND_PREDEFINED = 0x02
    SEND_VALUE1 = 0x03
    SEND_VALUE3 = 0x04
    SET_TIMING = 0x05
    QUERY_STATUS = 0x06
    SEND_SYMBOLS = 0x07
    SET_MAVLINK_SOURCE = 0x08
    SET_AUTH_KEY = 0x0A
    ACK = 0x80
    STATUS = 0x81


class Result(IntEnum):
    OK = 0
    BAD_LENGTH = 1
    BAD_VALUE = 2
    BUSY = 3
    UNKNOWN_COMMAND = 4


BODIES = {
    Cmd.SET_MODE: Struct("mode" / Byte, "scheme" / Byte),  # scheme: 0 dynamic, 1 fixed, 2 ascii
    Cmd.SEND_PREDEFINED: Struct("mode" / Byte, "count" / Byte, "symbols" / Array(this.count, Byte)),
    Cmd.SEND_VALUE1: Struct("sensor" / Byte, "axis" / Byte, "value" / Float32l),
    Cmd.SEND_VALUE3: Struct("sensor" / Byte, "x" / Float32l, "y" / Float32l, "z" / Float32l),
    Cmd.SET_TIMING: Struct("pulse_period_us" / Int16ul, "pulse_on_us" / Int16ul, "symbol_off_periods" / Byte,
                           "message_gap_periods" / Byte, "transmission_gap_periods" / Byte, "redundancy" / Byte,
                           "online_period_ms" / Int16ul),
    Cmd.QUERY_STATUS: Struct(),
    Cmd.SEND_SYMBOLS: Struct("led_mask" / Byte, "count" / Byte, "symbols" / Array(this.count, Byte)),
    # the flight controller the transmitter takes MAVLink values from: sysid 0 (with compid 0) =
    # automatic, the first autopilot heartbeat; compid 0 = any component of sysid that is an autopilot
    Cmd.SET_MAVLINK_SOURCE: Struct("sysid" / Byte, "compid" / Byte),
    # the 32-byte key of the authenticated framing (SPEC.md 1, Authentication), kept in EEPROM;
    # BAD_VALUE when the transmitter's codebook has no link.auth
    Cmd.SET_AUTH_KEY: Struct("key" / Bytes(32)),
    Cmd.ACK: Struct("type" / Byte, "seq" / Byte, "result" / Byte),
    Cmd.STATUS: Struct("mode" / Byte, "scheme" / Byte, "fingerprint" / Int64ul, "frames_ok" / Int16ul,
                       "frames_rejected" / Int16ul, "mavlink_ok" / Int16ul, "mavlink_bad" / Int16ul,
                       "queue" / Byte, "imu_ok" / Byte, "uptime_ms" / Int32ul, "transmissions" / Int16ul,
                       # MAVLink input (issue 15), appended; the same order as HostStatus in
                       # firmware src/hostlink.h
                       "mav_unknown" / Int16ul, "mav_bad_crc" / Int16ul, "mav_garbage" / Int16ul,
                       "mav_overrun" / Int16ul, "mav_filtered" / Int16ul, "fc_stale" / Int16ul,
                       "fc_sysid" / Byte, "fc_compid" / Byte, "fc_link" / Byte,
                       "imu_addr" / Byte, "late_aborts" / Int16ul, "mag_overflows" / Int16ul),
}
SCHEME_CODES = {"dynamic": 0, "fixed": 1, "ascii": 2}

# The firmware's SET_TIMING rule (SPEC.md Sect. 6; firmware src/timeline.h link_params_valid, issue 14):
# t_p and t_on in whole µs (the wire's unit; the firmware's timer ticks every 0.5 µs), and the edge
# grid gcd(t_on, t_p - t_on) >= 50 µs. B, G, G_T are whole t_p, so every edge time of a transmission
# is a multiple of that grid and two distinct edges, on any LEDs, are at least one grid apart; the
# firmware precomputes its port writes into a ring and spends ~570-770 cycles per LED event (compare
# interrupt ~230, edge generator ~255-450, UART interrupts ~80 at full line rate, measured in simavr):
# 800 cycles = 50 µs at 16 MHz keeps every edge within 0.4 µs at t_p = 100 µs with both UARTs busy,
# a 40 µs grid would leave the main loop next to nothing. Its edge generator counts each LED's next
# edge in 16 bits of the grid, so (t_off + G) / grid must stay below 65535.
FIRMWARE_TIME_QUANTUM_US = 1
FIRMWARE_MIN_EDGE_GAP_US = 50
FIRMWARE_MAX_GRID_COUNT = 0xFFFF


def firmware_timing_problem(pulse_period_us: int, pulse_on_us: int, symbol_off_periods: int | None = None,
                            message_gap_periods: int | None = None, frame_periods: int | None = None) -> str | None:
    """Why the firmware would answer SET_TIMING with BAD_VALUE for this t_p / t_on (its edge-grid
    rule, and with B and G given in t_p also its 16-bit countdown limit, with ``frame_periods`` (the
    firmware codebook's fixed frame in t_p) also for the fixed frame + G; the link rules B < G < G_T
    etc. are the codebook's), or ``None`` when it accepts them."""
    import math

    gap = FIRMWARE_MIN_EDGE_GAP_US
    if not 0 < pulse_on_us < pulse_period_us:
        return f"t_on ({pulse_on_us} us) must be in (0, t_p = {pulse_period_us} us)"
    g = math.gcd(pulse_on_us, pulse_period_us - pulse_on_us)
    if g < gap:
        return (f"edge grid gcd(t_on, t_p - t_on) = {g} us < {gap} us: distinct LED edges could come "
                f"closer than the firmware can schedule ({gap} us per LED event)")
    off = pulse_period_us - pulse_on_us
    for name, periods in (("B", symbol_off_periods), ("G", message_gap_periods)):
        if periods is not None and (off + periods * pulse_period_us) // g >= FIRMWARE_MAX_GRID_COUNT:
            return (f"t_off + {name} = {off + periods * pulse_period_us} us is {FIRMWARE_MAX_GRID_COUNT} or "
                    f"more edge grids ({g} us): beyond the firmware's 16-bit countdown")
    if frame_periods is not None and message_gap_periods is not None and (
            frame_periods * (pulse_period_us // g) + message_gap_periods * pulse_period_us // g
            >= FIRMWARE_MAX_GRID_COUNT):
        return (f"the fixed frame ({frame_periods} t_p) + G is {FIRMWARE_MAX_GRID_COUNT} or more edge grids "
                f"({g} us): beyond the firmware's 16-bit countdown")
    return None


def set_timing_fields(link, online_period_ms: int) -> dict:
    """The SET_TIMING body fields for a codebook's ``Link`` (``encode_frame(Cmd.SET_TIMING, seq,
    **set_timing_fields(cb.link, 3000))``)."""
    return dict(pulse_period_us=link.pulse_period_us, pulse_on_us=link.pulse_on_us,
                symbol_off_periods=link.symbol_off_periods, message_gap_periods=link.message_gap_periods,
                transmission_gap_periods=link.transmission_gap_periods, redundancy=link.redundancy,
                online_period_ms=int(online_period_ms))


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE; crc16(b"123456789") == 0x29B1."""
    crc = 0xFFFF
    for b in data:
        crc ^= b << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def cobs_encode(data: bytes) -> bytes:
    out = bytearray()
    block = bytearray()
    for b in data:
        if b == 0:
            out.append(len(block) + 1)
            out += block
            block.clear()
        else:
            block.append(b)
            if len(block) == 254:
                out.append(255)
                out += block
                block.clear()
    out.append(len(block) + 1)
    out += block
    return bytes(out)


def cobs_decode(data: bytes) -> bytes:
    out = bytearray()
    i = 0
    while i < len(data):
        code = data[i]
        if code == 0:
            raise FrameError("zero byte inside a COBS frame", i)
        end = i + code
        if end > len(data):
            raise FrameError("COBS block runs past the end of the frame", i)
        block = data[i + 1:end]
        if 0 in block:
            raise FrameError("zero byte inside a COBS frame", i + 1 + block.index(0))
        out += block
        i = end
        if code != 255 and i < len(data):
            out.append(0)
    return bytes(out)


@dataclass(frozen=True)
class Frame:
    type: int
    seq: int
    body: dict



def encode_frame(kind: Cmd, seq: int, /, **fields) -> bytes:
    """Wire bytes of one frame (COBS-encoded, with its 0x00 delimiter)."""
    body = BODIES[kind].build(fields)
    payload = bytes([int(kind), seq & 0xFF]) + body
    if len(payload) + 2 > MAX_PAYLOAD:
        raise FrameError(f"payload of {len(payload) + 2} bytes exceeds {MAX_PAYLOAD}")
    payload += crc16(payload).to_bytes(2, "little")
    return cobs_encode(payload) + b"\x00"


def decode_payload(frame: bytes, offset: int | None = None) -> Frame:
    """Decode one COBS frame (without its delimiter) into a Frame; FrameError when malformed."""
    try:
        payload = cobs_decode(frame)
    except FrameError as exc:
        raise FrameError(str(exc).split(": ", 1)[-1], (offset or 0) + (exc.offset or 0)) from None
    if len(payload) < 4:
        raise FrameError(f"frame of {len(payload)} bytes is shorter than type+seq+CRC", offset)
    if len(payload) > MAX_PAYLOAD:
        raise FrameError(f"frame of {len(payload)} bytes exceeds {MAX_PAYLOAD}", offset)
    data, crc = payload[:-2], int.from_bytes(payload[-2:], "little")
    if crc16(data) != crc:
        raise FrameError(f"CRC mismatch (got {crc:#06x}, want {crc16(data):#06x})", offset)
    kind, seq = data[0], data[1]
    if kind not in BODIES:
        raise FrameError(f"unknown frame type {kind:#04x}", offset)
    try:
        body = BODIES[Cmd(kind)].parse(data[2:])
        rebuilt = BODIES[Cmd(kind)].build(body)
    except ConstructError as exc:
        raise FrameError(f"bad body for {Cmd(kind).name}: {exc}", offset) from None
    if rebuilt != data[2:]:
        raise FrameError(f"body of {Cmd(kind).name} has {len(data) - 2} bytes, expected {len(rebuilt)}", offset)
    return Frame(kind, seq, {k: v for k, v in body.items() if not k.startswith("_")})


class FrameReader:
    """Splits a byte stream at 0x00 delimiters. Malformed frames are counted and skipped (policy:
    ``rejected`` counts them, ``errors`` keeps the last 16 with their byte offsets); never raises."""

    def __init__(self):
        self.buf = bytearray()
        self.offset = 0  # stream offset of buf[0]
        self.ok = 0
        self.rejected = 0
        self.errors: list[FrameError] = []

    def feed(self, data: bytes) -> list[Frame]:
        out = []
        self.buf += data
        while True:
            i = self.buf.find(0)
            if i < 0:
                if len(self.buf) > 2 * MAX_PAYLOAD:  # no delimiter for too long: garbage
                    self._reject(FrameError("no frame delimiter within the longest frame", self.offset))
                    self.offset += len(self.buf)
                    self.buf.clear()
                return out
            raw = bytes(self.buf[:i])
            start = self.offset
            del self.buf[: i + 1]
            self.offset += i + 1
            if not raw:
                continue  # empty frame: delimiter noise
            try:
                out.append(decode_payload(raw, start))
                self.ok += 1
            except FrameError as exc:
                self._reject(exc)

    def _reject(self, exc: FrameError) -> None:
        self.rejected += 1
        self.errors = (self.errors + [exc])[-16:]
