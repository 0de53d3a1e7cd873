"""Golden host-link frames for the firmware's native unit tests (tests/firmware/native/test_hostlink.cpp),
made with the protocol's own Python implementation (npulse.protocol.hostlink.encode_frame, messages):

    .venv/bin/python tests/firmware/gen_hostlink_golden.py          # writes native/hostlink_golden.h
    .venv/bin/python tests/firmware/gen_hostlink_golden.py --check  # fails when it is out of date

Every case is one frame as the host sends it, the firmware's expected answer (result, or none for a
rejected frame), that ACK's wire bytes, and for an accepted send the per-LED symbol indices of the
transmission (npulse.protocol.messages). The expected results are the firmware's policy
(firmware/arduino/npulse_tx/src/hostlink.h).
"""

from __future__ import annotations

import math
import struct
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "tests" / "firmware" / "native" / "hostlink_golden.h"
sys.path.insert(0, str(ROOT))

from npulse.protocol import messages  # noqa: E402
from npulse.protocol.codebook import load_codebook  # noqa: E402
from npulse.protocol.hostlink import (Cmd, FrameError, Result, cobs_encode, crc16, decode_payload,  # noqa: E402
                                      encode_frame)

CB = load_codebook(ROOT / "codebooks" / "paper-90.yaml")
P = CB.link.leds
IDX = CB.index_of
MSGS = [i for i, s in enumerate(CB.symbols) if s.kind == "message"]
NONE = -1  # rejected without a reply


def raw(payload: bytes) -> bytes:
    """A frame with a valid CRC around any payload (type, seq, body)."""
    return cobs_encode(payload + crc16(payload).to_bytes(2, "little")) + b"\x00"


def f32(x: float) -> bytes:
    return struct.pack("<f", x)


def msg_name(i: int) -> str:
    return CB.symbols[i].text


def per_led(tr) -> list[list[int]]:
    return [[IDX[n] for n in m] for m in tr.per_led]


TIMING = dict(pulse_period_us=2000, pulse_on_us=1000, symbol_off_periods=5, message_gap_periods=15,
              transmission_gap_periods=50, redundancy=3, online_period_ms=3000)


def timing(**kw) -> dict:
    return {**TIMING, **kw}


def cases() -> list[tuple]:
    """(name, wire, type, seq, result, transmission per LED or None)."""
    c: list[tuple] = []

    def add(name, kind, seq, fields, result, tx=None):
        c.append((name, encode_frame(kind, seq, **fields), int(kind), seq, result, tx))

    def add_raw(name, payload, result, tx=None):
        c.append((name, raw(payload), payload[0], payload[1], result, tx))

    m = MSGS
    # SET_MODE
    add("set_mode_1_dynamic_seq0", Cmd.SET_MODE, 0, dict(mode=1, scheme=0), Result.OK)
    add("set_mode_2_fixed", Cmd.SET_MODE, 1, dict(mode=2, scheme=1), Result.OK)
    add("set_mode_3_led_ids", Cmd.SET_MODE, 2, dict(mode=3, scheme=0), Result.OK,
        per_led(messages.mode3_ids(CB)))
    add("set_mode_0", Cmd.SET_MODE, 3, dict(mode=0, scheme=0), Result.BAD_VALUE)
    add("set_mode_4", Cmd.SET_MODE, 4, dict(mode=4, scheme=0), Result.BAD_VALUE)
    add("set_mode_ascii_not_in_firmware", Cmd.SET_MODE, 5, dict(mode=1, scheme=2), Result.BAD_VALUE)
    add("set_mode_scheme_3", Cmd.SET_MODE, 6, dict(mode=1, scheme=3), Result.BAD_VALUE)
    add_raw("set_mode_long_body", bytes([1, 7, 1, 0, 0]), Result.BAD_LENGTH)
    # SEND_PREDEFINED
    add("predefined_mode1", Cmd.SEND_PREDEFINED, 10, dict(mode=1, count=1, symbols=[IDX["IMU_FAULT"]]), Result.OK,
        per_led(messages.offline(CB, ["IMU fault"], 1)))
    four = m[:4]
    add("predefined_mode2_four", Cmd.SEND_PREDEFINED, 11, dict(mode=2, count=4, symbols=four), Result.OK,
        per_led(messages.offline(CB, [msg_name(i) for i in four], 2)))
    add("predefined_mode2_two", Cmd.SEND_PREDEFINED, 12, dict(mode=2, count=2, symbols=[m[-1], m[7]]), Result.OK,
        per_led(messages.offline(CB, [msg_name(m[-1]), msg_name(m[7])], 2)))
    add("predefined_mode1_two", Cmd.SEND_PREDEFINED, 13, dict(mode=1, count=2, symbols=m[:2]), Result.BAD_VALUE)
    add("predefined_mode2_five", Cmd.SEND_PREDEFINED, 14, dict(mode=2, count=5, symbols=m[:5]), Result.BAD_VALUE)
    add("predefined_mode2_none", Cmd.SEND_PREDEFINED, 15, dict(mode=2, count=0, symbols=[]), Result.BAD_VALUE)
    add("predefined_mode3", Cmd.SEND_PREDEFINED, 16, dict(mode=3, count=1, symbols=m[:1]), Result.BAD_VALUE)
    add("predefined_digit", Cmd.SEND_PREDEFINED, 17, dict(mode=1, count=1, symbols=[IDX["5"]]), Result.BAD_VALUE)
    add("predefined_letter", Cmd.SEND_PREDEFINED, 18, dict(mode=1, count=1, symbols=[IDX["A"]]), Result.BAD_VALUE)
    add("predefined_led_id", Cmd.SEND_PREDEFINED, 19, dict(mode=1, count=1, symbols=[0]), Result.BAD_VALUE)
    add("predefined_index_90", Cmd.SEND_PREDEFINED, 20, dict(mode=1, count=1, symbols=[len(CB.symbols)]),
        Result.BAD_VALUE)
    add_raw("predefined_count_mismatch", bytes([2, 21, 1, 2, m[0]]), Result.BAD_LENGTH)
    add_raw("predefined_empty_body", bytes([2, 22]), Result.BAD_LENGTH)
    # SEND_VALUE1 / SEND_VALUE3
    add("value1", Cmd.SEND_VALUE1, 30, dict(sensor=2, axis=1, value=0.258), Result.OK,
        per_led(messages.mode1_value(CB, 2, 1, 0.258)))
    add("value1_zero_seq0", Cmd.SEND_VALUE1, 0, dict(sensor=1, axis=3, value=0.0), Result.OK,
        per_led(messages.mode1_value(CB, 1, 3, 0.0)))
    add("value1_negative", Cmd.SEND_VALUE1, 31, dict(sensor=6, axis=2, value=-1234.5), Result.OK,
        per_led(messages.mode1_value(CB, 6, 2, -1234.5)))
    add("value1_saturates", Cmd.SEND_VALUE1, 32, dict(sensor=5, axis=1, value=1e20), Result.OK,
        per_led(messages.mode1_value(CB, 5, 1, 1e20, saturate=True)))
    add("value1_nan", Cmd.SEND_VALUE1, 33, dict(sensor=2, axis=1, value=math.nan), Result.BAD_VALUE)
    add("value1_inf", Cmd.SEND_VALUE1, 34, dict(sensor=2, axis=1, value=math.inf), Result.BAD_VALUE)
    add("value1_minus_inf", Cmd.SEND_VALUE1, 35, dict(sensor=2, axis=1, value=-math.inf), Result.BAD_VALUE)
    add("value1_sensor_0", Cmd.SEND_VALUE1, 36, dict(sensor=0, axis=1, value=1.0), Result.BAD_VALUE)
    add("value1_sensor_7", Cmd.SEND_VALUE1, 37, dict(sensor=7, axis=1, value=1.0), Result.BAD_VALUE)
    add("value1_axis_0", Cmd.SEND_VALUE1, 38, dict(sensor=1, axis=0, value=1.0), Result.BAD_VALUE)
    add("value1_axis_4", Cmd.SEND_VALUE1, 39, dict(sensor=1, axis=4, value=1.0), Result.BAD_VALUE)
    add_raw("value1_short", bytes([3, 40, 2, 1]) + f32(1.0)[:3], Result.BAD_LENGTH)
    add("value3", Cmd.SEND_VALUE3, 41, dict(sensor=1, x=0.12, y=-9.81, z=53000.0), Result.OK,
        per_led(messages.mode2_values(CB, 1, [0.12, -9.81, 53000.0])))
    add("value3_tiny_saturates", Cmd.SEND_VALUE3, 42, dict(sensor=3, x=1e-12, y=2.0, z=-3.0), Result.OK,
        per_led(messages.mode2_values(CB, 3, [1e-12, 2.0, -3.0], saturate=True)))
    # a NaN component is unavailable: its LED stays dark (SPEC Sect. 3); inf is still a bad value
    add("value3_nan_y", Cmd.SEND_VALUE3, 43, dict(sensor=1, x=1.0, y=math.nan, z=1.0), Result.OK,
        per_led(messages.mode2_values(CB, 1, {"x": 1.0, "z": 1.0})))
    add("value3_nan_xz", Cmd.SEND_VALUE3, 46, dict(sensor=5, x=math.nan, y=12.5, z=math.nan), Result.OK,
        per_led(messages.mode2_values(CB, 5, {"y": 12.5})))
    add("value3_all_nan", Cmd.SEND_VALUE3, 47, dict(sensor=1, x=math.nan, y=math.nan, z=math.nan),
        Result.BAD_VALUE)
    add("value3_inf_z", Cmd.SEND_VALUE3, 48, dict(sensor=1, x=1.0, y=math.nan, z=math.inf), Result.BAD_VALUE)
    add("value3_sensor_9", Cmd.SEND_VALUE3, 44, dict(sensor=9, x=1.0, y=1.0, z=1.0), Result.BAD_VALUE)
    add_raw("value3_long", bytes([4, 45, 1]) + f32(1.0) * 3 + b"\x00", Result.BAD_LENGTH)
    # SET_TIMING
    add("timing_default", Cmd.SET_TIMING, 50, timing(), Result.OK)
    add("timing_fast", Cmd.SET_TIMING, 51, timing(pulse_period_us=1200, pulse_on_us=600, symbol_off_periods=4,
                                                   message_gap_periods=12, transmission_gap_periods=40,
                                                   redundancy=2, online_period_ms=1000), Result.OK)
    # 1 µs resolution with the edge grid gcd(ON, OFF) >= 100 µs (issue 14): t_p 2005 / ON 1000 and
    # ON 1005 (grid 5 µs) are not accepted
    add("timing_period_not_10us", Cmd.SET_TIMING, 52, timing(pulse_period_us=2005), Result.BAD_VALUE)
    add("timing_on_not_10us", Cmd.SET_TIMING, 53, timing(pulse_on_us=1005), Result.BAD_VALUE)
    # t_p 300 µs / ON 150, t_p 2300 / ON 1150, t_p 250 / ON 125 (not a multiple of 10 µs), t_p 200 /
    # ON 100, t_p 160 / ON 80 and t_p 100 / ON 50 (grid 50 µs, the limit; issue 14) are accepted;
    # t_p 80 / ON 40 (grid 40 µs), ON 1020 / OFF 980 (grid 20 µs) and t_p 2025 / ON 1000 (grid 25 µs)
    # are not
    add("timing_tp300us", Cmd.SET_TIMING, 70, timing(pulse_period_us=300, pulse_on_us=150), Result.OK)
    add("timing_period_2300us", Cmd.SET_TIMING, 71, timing(pulse_period_us=2300, pulse_on_us=1150), Result.OK)
    add("timing_tp100us", Cmd.SET_TIMING, 72, timing(pulse_period_us=100, pulse_on_us=50), Result.OK)
    add("timing_edge_gap_20us", Cmd.SET_TIMING, 73, timing(pulse_on_us=1020), Result.BAD_VALUE)
    add("timing_edge_gap_25us", Cmd.SET_TIMING, 74, timing(pulse_period_us=2025), Result.BAD_VALUE)
    add("timing_tp250us", Cmd.SET_TIMING, 75, timing(pulse_period_us=250, pulse_on_us=125), Result.OK)
    add("timing_tp200us", Cmd.SET_TIMING, 76, timing(pulse_period_us=200, pulse_on_us=100), Result.OK)
    add("timing_tp160us", Cmd.SET_TIMING, 77, timing(pulse_period_us=160, pulse_on_us=80), Result.OK)
    add("timing_tp80us", Cmd.SET_TIMING, 78, timing(pulse_period_us=80, pulse_on_us=40), Result.BAD_VALUE)
    add("timing_on_eq_period", Cmd.SET_TIMING, 54, timing(pulse_on_us=2000), Result.BAD_VALUE)
    add("timing_on_0", Cmd.SET_TIMING, 55, timing(pulse_on_us=0), Result.BAD_VALUE)
    add("timing_period_0", Cmd.SET_TIMING, 56, timing(pulse_period_us=0, pulse_on_us=0), Result.BAD_VALUE)
    add("timing_b_0", Cmd.SET_TIMING, 57, timing(symbol_off_periods=0), Result.BAD_VALUE)
    add("timing_g_eq_b", Cmd.SET_TIMING, 58, timing(message_gap_periods=5), Result.BAD_VALUE)
    add("timing_gt_eq_g", Cmd.SET_TIMING, 59, timing(transmission_gap_periods=15), Result.BAD_VALUE)
    add("timing_r_0", Cmd.SET_TIMING, 60, timing(redundancy=0), Result.BAD_VALUE)
    add("timing_online_0", Cmd.SET_TIMING, 61, timing(online_period_ms=0), Result.BAD_VALUE)
    add("timing_b_too_long", Cmd.SET_TIMING, 62, timing(pulse_period_us=60000, pulse_on_us=30000,
                                                        symbol_off_periods=200, message_gap_periods=201,
                                                        transmission_gap_periods=202), Result.BAD_VALUE)
    add_raw("timing_short", bytes([5, 63]) + struct.pack("<HHBBBB", 2000, 1000, 5, 15, 50, 3) + b"\xb8",
            Result.BAD_LENGTH)
    # SET_MAVLINK_SOURCE
    add("mavlink_source_auto", Cmd.SET_MAVLINK_SOURCE, 64, dict(sysid=0, compid=0), Result.OK)
    add("mavlink_source_1_1", Cmd.SET_MAVLINK_SOURCE, 65, dict(sysid=1, compid=1), Result.OK)
    add("mavlink_source_sys_any_comp", Cmd.SET_MAVLINK_SOURCE, 66, dict(sysid=7, compid=0), Result.OK)
    add("mavlink_source_comp_without_sys", Cmd.SET_MAVLINK_SOURCE, 67, dict(sysid=0, compid=1), Result.BAD_VALUE)
    add_raw("mavlink_source_short", bytes([8, 68, 1]), Result.BAD_LENGTH)
    # SET_AUTH_KEY: the shipped firmware (paper-90) has no link.auth (tests/firmware/test_firmware_auth.py
    # sets a key in the authenticated build)
    add("auth_key_without_link_auth", Cmd.SET_AUTH_KEY, 69, dict(key=bytes(range(32))), Result.BAD_VALUE)
    add_raw("auth_key_short", bytes([0x0A, 75]) + bytes(range(1, 32)), Result.BAD_LENGTH)
    # QUERY_STATUS with a body
    add_raw("query_status_with_body", bytes([6, 70, 0]), Result.BAD_LENGTH)
    # SEND_SYMBOLS
    abc = [IDX["A"], IDX["B"], IDX["C"]]
    add("symbols_all_leds", Cmd.SEND_SYMBOLS, 80, dict(led_mask=0xF, count=3, symbols=abc), Result.OK,
        [abc] * P)
    add("symbols_leds_1_3", Cmd.SEND_SYMBOLS, 81, dict(led_mask=0x5, count=2, symbols=[0, 89]), Result.OK,
        [[0, 89], [], [0, 89], []])
    s32 = [(7 * k) % 90 for k in range(32)]
    add("symbols_32", Cmd.SEND_SYMBOLS, 82, dict(led_mask=0x8, count=32, symbols=s32), Result.OK,
        [[], [], [], s32])
    add("symbols_33", Cmd.SEND_SYMBOLS, 83, dict(led_mask=0x8, count=33, symbols=[1] * 33), Result.BAD_VALUE)
    add("symbols_mask_0", Cmd.SEND_SYMBOLS, 84, dict(led_mask=0, count=1, symbols=[1]), Result.BAD_VALUE)
    add("symbols_mask_led5", Cmd.SEND_SYMBOLS, 85, dict(led_mask=0x11, count=1, symbols=[1]), Result.BAD_VALUE)
    add("symbols_index_90", Cmd.SEND_SYMBOLS, 86, dict(led_mask=1, count=2, symbols=[1, 90]), Result.BAD_VALUE)
    add("symbols_none", Cmd.SEND_SYMBOLS, 87, dict(led_mask=1, count=0, symbols=[]), Result.BAD_VALUE)
    add_raw("symbols_count_mismatch", bytes([7, 88, 1, 3, 1, 2]), Result.BAD_LENGTH)
    # not commands: ACK result 4, counted as rejected
    add_raw("unknown_type_0x42", bytes([0x42, 90, 1, 2, 3]), Result.UNKNOWN_COMMAND)
    add_raw("unknown_type_0x00", bytes([0x00, 91]), Result.UNKNOWN_COMMAND)
    add("ack_from_host", Cmd.ACK, 92, dict(type=1, seq=2, result=0), Result.UNKNOWN_COMMAND)
    # rejected without a reply
    good = encode_frame(Cmd.SET_MODE, 100, mode=1, scheme=0)
    bad = bytearray(good)
    bad[-2] ^= 0x01  # last CRC byte (still non-zero): a well-formed COBS frame with a bad CRC
    assert bad[-2] != 0
    try:
        decode_payload(bytes(bad[:-1]))
        raise AssertionError("the bad-CRC case decodes")
    except FrameError as exc:
        assert "CRC" in str(exc), exc
    c.append(("bad_crc", bytes(bad), 1, 100, NONE, None))
    c.append(("bad_cobs_block_past_end", b"\x09\x01\x02\x03\x00", 0, 0, NONE, None))
    c.append(("payload_3_bytes", cobs_encode(b"\x06\x01\x02") + b"\x00", 0, 0, NONE, None))
    c.append(("payload_empty", b"\x01\x00", 0, 0, NONE, None))
    c.append(("payload_65_bytes", raw(bytes([7, 101, 1, 59]) + bytes(range(1, 60))), 7, 101, NONE, None))
    c.append(("no_delimiter_200_bytes", bytes((k % 255) + 1 for k in range(200)) + b"\x00", 0, 0, NONE, None))
    return c


def status_golden() -> tuple[dict, bytes]:
    fields = dict(mode=1, scheme=1, fingerprint=int(CB.fingerprint, 16), frames_ok=0x1234, frames_rejected=0,
                  mavlink_ok=65535, mavlink_bad=258, queue=3, imu_ok=1, uptime_ms=0x89ABCDEF, transmissions=7,
                  mav_unknown=0x0102, mav_bad_crc=0x0304, mav_garbage=0x0506, mav_overrun=0x0708,
                  mav_filtered=0x090A, fc_stale=0x0B0C, fc_sysid=0x0D, fc_compid=0x0E, fc_link=2,
                  imu_addr=0x69, late_aborts=0x0102, mag_overflows=0xFEDC)
    return fields, encode_frame(Cmd.STATUS, 0x5A, **fields)


def arr(b: bytes) -> str:
    return "{" + ", ".join(f"0x{x:02x}" for x in b) + "}"


def render() -> str:
    lines = ["// DO NOT EDIT: generated by tests/firmware/gen_hostlink_golden.py from npulse.protocol.hostlink",
             "// (encode_frame) and npulse.protocol.messages. Regenerate after a protocol change.",
             "#pragma once", "#include <stdint.h>", "", "namespace golden {", "",
             f"constexpr uint64_t kFingerprint = 0x{CB.fingerprint}ULL;", "",
             "struct Case {", "  const char* name;", "  const uint8_t* wire;", "  uint16_t wire_len;",
             "  int result;  // -1: rejected without a reply", "  uint8_t type, seq;",
             "  const uint8_t* reply;  // the ACK's wire bytes (result >= 0)", "  uint8_t reply_len;",
             "  bool queued;  // an accepted transmission: its symbols per LED", f"  uint8_t n[{P}];",
             f"  uint8_t sym[{P}][32];", "};", ""]
    rows = []
    for k, (name, wire, kind, seq, result, tx) in enumerate(cases()):
        lines.append(f"static const uint8_t kWire{k}[] = {arr(wire)};  // {name}")
        if result != NONE:
            ack = encode_frame(Cmd.ACK, seq, type=kind, seq=seq, result=int(result))
            lines.append(f"static const uint8_t kReply{k}[] = {arr(ack)};")
            reply, rlen = f"kReply{k}", len(ack)
        else:
            reply, rlen = "nullptr", 0
        if tx is not None:
            n = "{" + ", ".join(str(len(m)) for m in tx) + "}"
            sym = "{" + ", ".join(arr(bytes(m)) if m else "{0}" for m in tx) + "}"
        else:
            n, sym = "{0}", "{{0}}"
        rows.append(f'    {{"{name}", kWire{k}, {len(wire)}, {int(result)}, 0x{kind:02x}, {seq}, {reply}, {rlen}, '
                    f'{"true" if tx is not None else "false"}, {n}, {sym}}},')
    lines += ["", "static const Case kCases[] = {", *rows, "};",
              "static const unsigned kCaseCount = sizeof(kCases) / sizeof(kCases[0]);", ""]
    fields, wire = status_golden()
    lines.append("// STATUS with these fields (seq 0x5a), as npulse.protocol.hostlink encodes it")
    lines.append("static const uint8_t kStatusSeq = 0x5a;")
    for k, v in fields.items():
        lines.append(f"static const uint64_t kStatus_{k} = {v}ULL;")
    lines.append(f"static const uint8_t kStatusWire[] = {arr(wire)};")
    lines += ["", "}  // namespace golden", ""]
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    text = render()
    if "--check" in argv:
        if not OUT.is_file() or OUT.read_text() != text:
            print(f"{OUT.relative_to(ROOT)} is out of date: run {Path(__file__).relative_to(ROOT)}")
            return 1
        return 0
    OUT.write_text(text)
    print(f"wrote {OUT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
