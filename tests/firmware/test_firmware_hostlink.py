"""The host link (SPEC.md Sect. 6) through the real firmware ELF in simavr: frames made with
npulse.protocol.hostlink.encode_frame go into UART0, the replies come back out of UART0 and are parsed
with npulse.protocol.hostlink.FrameReader. Every command is acknowledged with its seq; STATUS carries
the codebook fingerprint and the counters; sends blink the Python timeline (±10 µs) and decode to what
was sent; garbage and bad-CRC frames are rejected and counted; host frames at full rate plus garbage
on both UARTs cost no edge accuracy (issue 3, test 4)."""

from __future__ import annotations

import math
import random
import re
from dataclasses import replace

import pytest

import fwsim
from fwsim import ROOT

from npulse.protocol import messages
from npulse.protocol.codebook import load_codebook
from npulse.protocol.generated import Paper90Codec
from npulse.protocol.hostlink import Cmd, FrameReader, Result, cobs_encode, crc16, encode_frame
from npulse.protocol.messages import Transmission
from npulse.protocol.timeline import build_timeline

_missing = fwsim.toolchain_missing()
pytestmark = pytest.mark.skipif(_missing is not None, reason=f"AVR toolchain: {_missing}")

CB = load_codebook(ROOT / "codebooks" / "paper-90.yaml")
P = CB.link.leds
IDX = CB.index_of
MSGS = [i for i, s in enumerate(CB.symbols) if s.kind == "message"]
TOL_US = 10.0
FINGERPRINT = int(Paper90Codec.FINGERPRINT, 16)
EMPTY_SCRIPT = fwsim.script_bytes(b"")  # the firmware blinks only what the host sends
TIMING = dict(pulse_period_us=2000, pulse_on_us=1000, symbol_off_periods=5, message_gap_periods=15,
              transmission_gap_periods=50, redundancy=3, online_period_ms=3000)


@pytest.fixture(scope="module", autouse=True)
def built():
    fwsim.make("firmware", "simavr-harness")


def raw_frame(payload: bytes) -> bytes:
    """A frame with a valid CRC around any payload (type, seq, body)."""
    return cobs_encode(payload + crc16(payload).to_bytes(2, "little")) + b"\x00"


def bad_crc(frame: bytes) -> bytes:
    b = bytearray(frame)
    b[-2] = b[-2] ^ 0x01 or 0x03  # the last CRC byte, kept non-zero
    return bytes(b)


def half_unit(x: float) -> float:
    return 0.0 if x == 0 else 0.005 * 10 ** math.floor(math.log10(abs(x)) + 1e-12)


def run(tmp_path, time_us: int, *, timed: list[tuple[int, bytes]] | None = None, stream: bytes | None = None,
        extra: list[str] | None = None):
    """Run the firmware with the empty script; returns (SimEdges, reply frames, FrameReader)."""
    args = ["--uart0-out", str(tmp_path / "u0out.bin")]
    if timed is not None:
        (tmp_path / "u0.bin").write_bytes(fwsim.timed_chunks(timed))
        args += ["--uart0-timed", str(tmp_path / "u0.bin")]
    if stream is not None:
        (tmp_path / "u0.bin").write_bytes(stream)
        args += ["--uart0", str(tmp_path / "u0.bin")]
    sim = fwsim.run_harness(tmp_path, time_us, eeprom=EMPTY_SCRIPT, extra=args + (extra or []))
    reader = FrameReader()
    frames = reader.feed((tmp_path / "u0out.bin").read_bytes())
    return sim, frames, reader


def acks(frames):
    return [(f.body["type"], f.seq, f.body["result"]) for f in frames if f.type == Cmd.ACK]


def statuses(frames):
    return [f for f in frames if f.type == Cmd.STATUS]


def test_every_command_acknowledged_and_status(tmp_path):
    m = MSGS
    cmds = [  # (wire, type, seq, expected result)
        (encode_frame(Cmd.QUERY_STATUS, 1), Cmd.QUERY_STATUS, 1, Result.OK),
        (encode_frame(Cmd.SET_MODE, 2, mode=1, scheme=1), Cmd.SET_MODE, 2, Result.OK),
        (encode_frame(Cmd.SET_MODE, 3, mode=2, scheme=2), Cmd.SET_MODE, 3, Result.BAD_VALUE),  # ascii
        (encode_frame(Cmd.SET_TIMING, 4, **TIMING), Cmd.SET_TIMING, 4, Result.OK),
        (encode_frame(Cmd.SET_TIMING, 5, **{**TIMING, "pulse_on_us": 1005}), Cmd.SET_TIMING, 5, Result.BAD_VALUE),
        (encode_frame(Cmd.SEND_VALUE1, 6, sensor=2, axis=1, value=0.258), Cmd.SEND_VALUE1, 6, Result.OK),
        (encode_frame(Cmd.SEND_VALUE1, 7, sensor=2, axis=1, value=math.nan), Cmd.SEND_VALUE1, 7, Result.BAD_VALUE),
        (encode_frame(Cmd.SEND_VALUE3, 8, sensor=1, x=1.0, y=2.0, z=3.0), Cmd.SEND_VALUE3, 8, Result.OK),
        (encode_frame(Cmd.SEND_PREDEFINED, 9, mode=1, count=1, symbols=[m[3]]), Cmd.SEND_PREDEFINED, 9, Result.OK),
        (encode_frame(Cmd.SEND_PREDEFINED, 10, mode=1, count=1, symbols=[IDX["7"]]), Cmd.SEND_PREDEFINED, 10,
         Result.BAD_VALUE),
        (encode_frame(Cmd.SEND_SYMBOLS, 11, led_mask=0, count=1, symbols=[1]), Cmd.SEND_SYMBOLS, 11,
         Result.BAD_VALUE),
        (raw_frame(bytes([Cmd.SET_MODE, 12, 1])), Cmd.SET_MODE, 12, Result.BAD_LENGTH),
        (raw_frame(bytes([0x42, 13, 1, 2])), 0x42, 13, Result.UNKNOWN_COMMAND),
        (encode_frame(Cmd.STATUS, 14, mode=1, scheme=0, fingerprint=0, frames_ok=0, frames_rejected=0, mavlink_ok=0,
                      mavlink_bad=0, queue=0, imu_ok=0, uptime_ms=0, transmissions=0, mav_unknown=0, mav_bad_crc=0,
                      mav_garbage=0, mav_overrun=0, mav_filtered=0, fc_stale=0, fc_sysid=0, fc_compid=0, fc_link=0,
                      imu_addr=0, late_aborts=0, mag_overflows=0),
         Cmd.STATUS, 14,
         Result.UNKNOWN_COMMAND),
        (encode_frame(Cmd.SEND_SYMBOLS, 15, led_mask=0b1001, count=2, symbols=[IDX["O"], IDX["K"]]),
         Cmd.SEND_SYMBOLS, 15, Result.OK),
    ]
    rnd = random.Random(11)
    junk = [bad_crc(encode_frame(Cmd.SET_MODE, 99, mode=1, scheme=0)),   # bad CRC: no reply
            bytes(rnd.randrange(1, 256) for _ in range(30)) + b"\x00",   # garbage
            b"\x05\x01\x02\x00",                                         # COBS block past the end
            bytes(rnd.randrange(1, 256) for _ in range(150)) + b"\x00",  # over 64 bytes
            encode_frame(Cmd.SET_MODE, 98, mode=1, scheme=0)[:5] + b"\x00"]  # truncated
    stream = b"".join(c[0] for c in cmds)
    final = encode_frame(Cmd.QUERY_STATUS, 200)
    sim, frames, reader = run(tmp_path, 400_000, timed=[(20_000, stream), (150_000, b"".join(junk)),
                                                        (300_000, final)])
    assert reader.rejected == 0, reader.errors  # the firmware's own frames are all well-formed
    want = [(int(t), s, int(r)) for _, t, s, r in cmds] + [(int(Cmd.QUERY_STATUS), 200, 0)]
    assert acks(frames) == want
    # QUERY_STATUS: STATUS (same seq) right before its ACK
    for i, f in enumerate(frames):
        if f.type == Cmd.STATUS:
            assert frames[i + 1].type == Cmd.ACK and frames[i + 1].seq == f.seq
    st = statuses(frames)
    assert [s.seq for s in st] == [1, 200]
    for s in st:
        assert s.body["fingerprint"] == FINGERPRINT == int(CB.fingerprint, 16)
        assert s.body["imu_ok"] == 0 and s.body["mavlink_ok"] == 0
    first, last = st[0].body, st[1].body
    assert first["frames_ok"] == 1 and first["frames_rejected"] == 0 and first["mode"] == 2
    # frames_ok: every decoded command, whatever its result; rejected: bad length, unknown type, junk
    n_ok = sum(1 for c in cmds if c[3] in (Result.OK, Result.BAD_VALUE, Result.BUSY)) + 1
    assert last["frames_ok"] == n_ok
    assert last["frames_rejected"] == 3 + len(junk)
    assert last["mode"] == 1 and last["scheme"] == 1  # SET_MODE 1, fixed
    assert 295 <= last["uptime_ms"] <= 310
    assert last["transmissions"] >= 1  # the first send is blinking
    assert last["queue"] <= 3


def test_sends_blink_the_python_timeline_and_decode(tmp_path):
    four = MSGS[:2] + MSGS[-2:]
    ok = [IDX["O"], IDX["K"]]
    cmds = [encode_frame(Cmd.SEND_VALUE1, 1, sensor=2, axis=1, value=0.258),
            encode_frame(Cmd.SEND_PREDEFINED, 2, mode=2, count=4, symbols=four),
            encode_frame(Cmd.SEND_SYMBOLS, 3, led_mask=0b0101, count=2, symbols=ok),
            encode_frame(Cmd.SET_MODE, 4, mode=3, scheme=0),
            encode_frame(Cmd.SEND_VALUE3, 5, sensor=1, x=0.12, y=-9.81, z=1234.5)]
    txs = [messages.mode1_value(CB, 2, 1, 0.258),
           messages.offline(CB, [CB.symbols[i].text for i in four], 2),
           Transmission(tuple(("O", "K") if k in (0, 2) else () for k in range(P))),
           messages.mode3_ids(CB),
           messages.mode2_values(CB, 1, [0.12, -9.81, 1234.5])]
    tl = build_timeline(CB, txs)
    # the last one comes 100 ms later: the queue holds 4 while the first waits for the scheduler
    sim, frames, _ = run(tmp_path, tl.end_us + 100_000, timed=[(10_000, b"".join(cmds[:4])), (100_000, cmds[4])])
    assert acks(frames) == [(3, 1, 0), (2, 2, 0), (7, 3, 0), (1, 4, 0), (4, 5, 0)]
    worst = fwsim.compare_edges(sim.per_led, list(tl.edges), TOL_US)
    assert worst <= 2.0, worst
    groups = fwsim.group_messages(fwsim.decode(CB, sim).messages)
    assert len(groups) == 5
    assert all(m.status == "ok" for g in groups for m in g), groups
    v1 = {m.content.value for m in groups[0]}
    assert [m.content.kind for m in groups[0]] == ["value1"] * P and len(v1) == 1
    assert abs(v1.pop() - 0.258) <= half_unit(0.258) * (1 + 1e-6)
    assert sorted(m.content.text for m in groups[1]) == sorted(CB.symbols[i].text for i in four)
    assert {(m.leds, m.symbols) for m in groups[2]} == {((0,), ("O", "K")), ((2,), ("O", "K"))}
    assert sorted(m.content.led_id for m in groups[3]) == [1, 2, 3, 4]
    by_led = {m.leds[0]: m.content for m in groups[4]}
    assert by_led[3].kind == "sensor"
    for led, w in zip(range(3), (0.12, -9.81, 1234.5)):
        assert by_led[led].kind == "value2" and abs(by_led[led].value - w) <= half_unit(w) * (1 + 1e-6)


def test_set_timing_changes_the_edges(tmp_path):
    fast = dict(pulse_period_us=1200, pulse_on_us=600, symbol_off_periods=4, message_gap_periods=12,
                transmission_gap_periods=40, redundancy=2, online_period_ms=1000)
    cmds = [encode_frame(Cmd.SET_TIMING, 1, **fast),
            encode_frame(Cmd.SET_TIMING, 2, **{**fast, "pulse_period_us": 1205}),  # not a multiple of 10 µs
            encode_frame(Cmd.SEND_VALUE1, 3, sensor=6, axis=3, value=-42.7),
            encode_frame(Cmd.SET_MODE, 4, mode=1, scheme=1),
            encode_frame(Cmd.SEND_SYMBOLS, 5, led_mask=0b1111, count=3, symbols=[IDX["H"], IDX["I"], 0])]
    link = replace(CB.link, **{k: v for k, v in fast.items() if k != "online_period_ms"})
    cb = replace(CB, link=link)
    tx1 = messages.mode1_value(cb, 6, 3, -42.7)
    tx2 = Transmission(tuple(("H", "I", CB.symbols[0].name) for _ in range(P)))
    tl1 = build_timeline(cb, [tx1])
    tl2 = build_timeline(cb, [tx2], scheme="fixed")
    sim, frames, _ = run(tmp_path, tl1.end_us + tl2.end_us + 200_000, timed=[(10_000, b"".join(cmds))])
    assert acks(frames) == [(5, 1, 0), (5, 2, Result.BAD_VALUE), (3, 3, 0), (1, 4, 0), (7, 5, 0)]
    # first the dynamic value with the new timing, then (G_T later) the fixed-scheme symbols
    t0 = min(e[0] for e in sim.per_led if len(e))
    split = t0 + tl1.end_us - link.G_T / 2  # end_us: the next transmission's start
    first = [e[e < split] for e in sim.per_led]
    second = [e[e >= split] for e in sim.per_led]
    assert fwsim.compare_edges(first, list(tl1.edges), TOL_US) <= 2.0
    assert fwsim.compare_edges(second, list(tl2.edges), TOL_US) <= 2.0
    s2 = min(e[0] for e in second if len(e))
    assert abs((s2 - t0) - tl1.end_us) <= 2.0  # chained exactly G_T after the value
    import numpy as np
    from npulse.protocol.decoder import decode_edges

    res = decode_edges(cb, [np.rint(e).astype(np.int64) for e in first])
    vals = {m.content.value for m in res.messages}
    assert len(res.messages) == P and len(vals) == 1
    assert abs(vals.pop() + 42.7) <= half_unit(42.7) * (1 + 1e-6)


def flood(rnd: random.Random, n_bytes: int):
    """Host frames back to back: valid commands (replies no longer than the frames), bad-CRC frames,
    garbage, truncated frames. Returns (stream, [(end offset, type, seq)] of the valid commands,
    [(end offset, frames_ok, frames_rejected) after each QUERY_STATUS])."""
    out = bytearray()
    valid, status_at = [], []
    ok = rejected = 0
    seq = 10
    while len(out) < n_bytes:
        seq = (seq + 1) & 0xFF
        k = rnd.randrange(12)
        if k < 4:
            f, t = encode_frame(Cmd.SET_TIMING, seq, **TIMING), Cmd.SET_TIMING
        elif k < 6:
            f, t = encode_frame(Cmd.SET_MODE, seq, mode=2, scheme=0), Cmd.SET_MODE
        elif k == 6 and rnd.random() < 0.3:
            f, t = encode_frame(Cmd.QUERY_STATUS, seq), Cmd.QUERY_STATUS
        elif k < 9:
            f, t = bad_crc(encode_frame(Cmd.SET_TIMING, seq, **TIMING)), None
        elif k < 11:
            f, t = bytes(rnd.randrange(1, 256) for _ in range(rnd.randrange(1, 40))) + b"\x00", None
        else:
            g = encode_frame(Cmd.SET_MODE, seq, mode=2, scheme=0)
            f, t = g[: rnd.randrange(1, len(g) - 1)] + b"\x00", None
        out += f
        if t is None:
            rejected += 1
        else:
            ok += 1
            valid.append((len(out), int(t), seq))
            if t == Cmd.QUERY_STATUS:
                status_at.append((len(out), ok, rejected))
    return bytes(out), valid, status_at


def test_full_rate_host_frames_and_garbage_on_both_uarts_keep_edges(tmp_path):
    rnd = random.Random(4)
    sends = [encode_frame(Cmd.SEND_VALUE1, 1, sensor=3, axis=2, value=-0.0731),
             encode_frame(Cmd.SEND_PREDEFINED, 2, mode=1, count=1, symbols=[IDX["IMU_FAULT"]]),
             encode_frame(Cmd.SEND_SYMBOLS, 3, led_mask=0b0110, count=3, symbols=[IDX["Z"], IDX["Q"], IDX["A"]])]
    txs = [messages.mode1_value(CB, 3, 2, -0.0731), messages.offline(CB, ["IMU fault"], 1),
           Transmission(tuple(("Z", "Q", "A") if k in (1, 2) else () for k in range(P)))]
    tl = build_timeline(CB, txs)
    t_us = tl.end_us + 60_000
    head = b"".join(sends)
    body, valid, status_at = flood(rnd, int(t_us * 11.6e-3))
    stream = head + body
    (tmp_path / "u1.bin").write_bytes(rnd.randbytes(int(t_us * 5.8e-3)))
    sim, frames, reader = run(tmp_path, t_us, stream=stream, extra=["--uart1", str(tmp_path / "u1.bin")])
    assert reader.rejected == 0, reader.errors
    fed = [int(x) for x in re.findall(r"uart\d fed (\d+)/", sim.stderr)]
    rates = [float(x) for x in re.findall(r"\((\d+) B/s", sim.stderr)]
    assert fed[0] > 10_000 and rates[0] > 9000 and rates[1] > 4500, sim.stderr  # line rate on both
    # every valid command that was in well before the end is acknowledged, in order, with its seq
    done = [(t, s) for end, t, s in valid if end + len(head) < fed[0] - 300]
    got = [(t, s, r) for t, s, r in acks(frames)]
    assert got[:3] == [(3, 1, 0), (2, 2, 0), (7, 3, 0)]
    assert [(t, s) for t, s, _ in got[3:3 + len(done)]] == done
    assert all(r == 0 for _, _, r in got)
    # every STATUS counts exactly: frames_ok = decoded commands, frames_rejected = bad frames before it
    st = statuses(frames)
    want = [(ok + 3, rej) for end, ok, rej in status_at if end + len(head) < fed[0] - 300]
    assert len(st) >= len(want) >= 5
    assert [(s.body["frames_ok"], s.body["frames_rejected"]) for s in st[:len(want)]] == want
    assert max(s.body["mavlink_bad"] for s in st) > 0  # UART1 garbage counted
    # and the LEDs: the Python timeline, within the design's tick-level accuracy
    worst = fwsim.compare_edges(sim.per_led, list(tl.edges), TOL_US)
    assert worst <= 2.0, f"worst edge deviation {worst} µs"
    groups = fwsim.group_messages(fwsim.decode(CB, sim).messages)
    assert len(groups) == 3 and all(m.status == "ok" for g in groups for m in g)
    v = {m.content.value for m in groups[0]}
    assert len(v) == 1 and abs(v.pop() + 0.0731) <= half_unit(0.0731) * (1 + 1e-6)
    assert {m.content.text for m in groups[1]} == {"IMU fault"}


def test_hostlink_golden_header_up_to_date():
    """tests/firmware/native/hostlink_golden.h is what gen_hostlink_golden.py makes from the protocol."""
    import subprocess
    import sys

    r = subprocess.run([sys.executable, str(ROOT / "tests" / "firmware" / "gen_hostlink_golden.py"), "--check"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr


def test_send_value3_nan_axis_leaves_its_led_dark(tmp_path):
    """SPEC Sect. 3 "Unavailable values" through the ELF: SEND_VALUE3 with y = NaN blinks x and z
    and the sensor, LED 2 stays dark (the old firmware answered BAD_VALUE); the edges are the
    Python timeline's for {x, z}; all three NaN is BAD_VALUE, inf is BAD_VALUE."""
    cmds = [encode_frame(Cmd.SEND_VALUE3, 1, sensor=5, x=16.22, y=math.nan, z=-3.5),
            encode_frame(Cmd.SEND_VALUE3, 2, sensor=5, x=math.nan, y=math.nan, z=math.nan),
            encode_frame(Cmd.SEND_VALUE3, 3, sensor=5, x=1.0, y=math.inf, z=math.nan)]
    tl = build_timeline(CB, [messages.mode2_values(CB, 5, {"x": 16.22, "z": -3.5})])
    sim, frames, _ = run(tmp_path, tl.end_us + 100_000, timed=[(10_000, b"".join(cmds))])
    assert acks(frames) == [(4, 1, 0), (4, 2, Result.BAD_VALUE), (4, 3, Result.BAD_VALUE)]
    assert len(sim.per_led[1]) == 0
    assert fwsim.compare_edges(sim.per_led, list(tl.edges), TOL_US) <= 2.0
    groups = fwsim.group_messages(fwsim.decode(CB, sim).messages)
    assert len(groups) == 1 and all(m.status == "ok" for m in groups[0])
    by_led = {m.leds[0]: m.content for m in groups[0]}
    assert sorted(by_led) == [0, 2, 3] and by_led[3].kind == "sensor" and by_led[3].sensor == "battery"
    for led, w in ((0, 16.22), (2, -3.5)):
        assert abs(by_led[led].value - w) <= half_unit(w) * (1 + 1e-6)


def test_uart0_bytes_lost_to_a_full_ring_are_counted(tmp_path):
    """Issue 14: UART0's receive ring (1023 bytes, src/byte_ring.h) never drops silently. A main loop
    slower than the host's line rate (the -DNPULSE_SLOW_LOOP_US=15000 build: 32 bytes per 15 ms pass)
    under 7200 bytes of SET_MODE frames back to back (each followed by 4 delimiters: its 9-byte ACK
    must fit the line rate out) loses bytes: STATUS counts each in frames_rejected, and the frames
    the loss broke get no ACK; the normal build ACKs every frame."""
    fwsim.make("firmware", "FW_BUILD=build/firmware-slowloop", "FW_DEFINES=-DNPULSE_SLOW_LOOP_US=15000")
    flood = b"".join(encode_frame(Cmd.SET_MODE, i & 0xFF, mode=2, scheme=0) + bytes(4) for i in range(600))
    (tmp_path / "u0.bin").write_bytes(fwsim.timed_chunks([(10_000, flood),
                                                           (2_500_000, encode_frame(Cmd.QUERY_STATUS, 77))]))
    got = {}
    for name, elf in (("slow", ROOT / "build" / "firmware-slowloop" / "npulse_tx.elf"), ("normal", fwsim.ELF)):
        sim = fwsim.run_harness(tmp_path, 2_800_000, eeprom=EMPTY_SCRIPT, elf=elf,
                                extra=["--uart0-timed", str(tmp_path / "u0.bin"), "--uart0-out", str(tmp_path / "u0out.bin")])
        frames = FrameReader().feed((tmp_path / "u0out.bin").read_bytes())
        st = [f for f in frames if f.type == Cmd.STATUS and f.seq == 77]
        assert len(st) == 1, sim.stderr
        got[name] = (st[0].body, len([f for f in frames if f.type == Cmd.ACK and f.body["type"] == Cmd.SET_MODE]))
    (normal, normal_acks), (slow, slow_acks) = got["normal"], got["slow"]
    assert normal_acks == 600 and normal["frames_ok"] == 601 and normal["frames_rejected"] == 0
    lost = slow["frames_rejected"]  # one per byte lost (and one per frame the loss broke)
    assert lost > 1000 and slow_acks < 600 and slow["frames_ok"] == slow_acks + 1
    print(f"slow main loop: {600 - slow_acks} of 600 frames lost, frames_rejected {lost}")
