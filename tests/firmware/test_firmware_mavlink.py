"""MAVLink 2 telemetry on UART1 (made with pymavlink), through the emulated firmware, out of the LED
edges and the protocol's reference decoder: ATTITUDE, battery and altitude values arrive within
Float5 precision; bad-CRC frames and garbage are dropped; no HEARTBEAT for 3 s gives
"Telemetry link lost"."""

from __future__ import annotations

import math
import random
import re

import pytest

import fwsim
from fwsim import ROOT

from npulse.protocol.codebook import load_codebook

_missing = fwsim.toolchain_missing()
pytestmark = pytest.mark.skipif(_missing is not None, reason=f"AVR toolchain: {_missing}")
mavlink2 = pytest.importorskip("pymavlink.dialects.v20.common", reason="pymavlink not installed")

CB = load_codebook(ROOT / "codebooks" / "paper-90.yaml")
P = CB.link.leds


@pytest.fixture(scope="module", autouse=True)
def built():
    fwsim.make("firmware", "simavr-harness")


def half_unit(x: float) -> float:
    return 0.0 if x == 0 else 0.005 * 10 ** math.floor(math.log10(abs(x)) + 1e-12)


def mode2(group):
    by_led = {m.leds[0]: m for m in group}
    assert sorted(by_led) == list(range(P)) and all(m.status == "ok" for m in group), group
    assert by_led[3].content.kind == "sensor", by_led[3].content
    vals = []
    for led, axis in zip(range(3), "xyz"):
        c = by_led[led].content
        assert c.kind == "value2" and c.axis == axis, c
        vals.append(c.value)
    return by_led[3].content.sensor, tuple(vals)


# Garbage without MAVLink start bytes: a 0xFD / 0xFE in garbage starts a frame that the parser walks
# to the length it claims (up to 282 bytes, README "MAVLink input"), which may cover real frames;
# test_native's mavlink_false_start_in_garbage measures that case.
NOSTART = [b for b in range(256) if b not in (0xFD, 0xFE)]


def fc_stream(seconds: int, rnd: random.Random) -> list[tuple[int, bytes]]:
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    chunks = []
    for k in range(seconds):
        b = b""
        b += mav.heartbeat_encode(2, 3, 0, 0, 4).pack(mav)  # quadrotor, ArduPilot, active
        b += bytes(rnd.choice(NOSTART) for _ in range(40))  # garbage
        bad = bytearray(mav.attitude_encode(k, 9.0, 9.0, 9.0, 0, 0, 0).pack(mav))
        bad[-1] ^= 0x5A  # bad CRC: must be dropped
        b += bytes(bad)
        b += mav.attitude_encode(k, 0.12, -0.34, 1.57, 0, 0, 0).pack(mav)
        b += mav.sys_status_encode(0, 0, 0, 0, 12600, 1530, 87, 0, 0, 0, 0, 0, 0).pack(mav)
        b += mav.global_position_int_encode(k, 0, 0, 123450, 45670, 0, 0, -250, 0).pack(mav)
        b += mav.scaled_imu_encode(k, 100, -200, 1000, 10, 20, -30, 250, -120, 400).pack(mav)
        b += bytes(rnd.choice(NOSTART) for _ in range(40))
        chunks.append((k * 1_000_000 + 1000, b))
    return chunks


def test_flight_controller_values_and_link_loss(tmp_path):
    rnd = random.Random(5)
    (tmp_path / "fc.bin").write_bytes(fwsim.timed_chunks(fc_stream(5, rnd)))  # heartbeats 0..4 s
    script = fwsim.script_bytes(fwsim.rec_online(2, 1000, 2))  # mode 2, 1 s, flight controller
    sim = fwsim.run_harness(tmp_path, 9_000_000, eeprom=script,
                            extra=["--uart1-timed", str(tmp_path / "fc.bin")])
    groups = fwsim.group_messages(fwsim.decode(CB, sim).messages)
    got = []
    for g in groups:
        if all(m.content.kind == "predefined" for m in g):
            assert {m.content.text for m in g} == {"Telemetry link lost"}
            got.append(("lost", None))
        else:
            got.append(mode2(g))
    names = [n for n, _ in got]
    # readings at ~0.9, 1.9, ... s; the last heartbeat came at 4.0 s: the link is lost after 7.0 s
    assert names[:8] == ["attitude", "battery", "altitude"] * 2 + ["attitude", "lost"], names
    want = {"attitude": (0.12, -0.34, 1.57), "battery": (12.6, 15.3, 87.0), "altitude": (45.67, 123.45, 2.5)}
    for name, vals in got[:6]:
        for v, w in zip(vals, want[name]):
            assert abs(v - w) <= half_unit(w) * (1 + 1e-6), (name, vals)
    # one reading per second, exactly (the scheduler chains the starts)
    starts = [g[0].start_us for g in groups[:8]]
    assert all(abs((b - a) - 1_000_000) <= 2 for a, b in zip(starts, starts[1:])), starts


def test_flight_controller_imu_source_and_mode1(tmp_path):
    rnd = random.Random(6)
    (tmp_path / "fc.bin").write_bytes(fwsim.timed_chunks(fc_stream(4, rnd)))
    script = fwsim.script_bytes(fwsim.rec_online(1, 1000, 4))  # mode 1, 1 s, FC IMU
    sim = fwsim.run_harness(tmp_path, 4_000_000, eeprom=script,
                            extra=["--uart1-timed", str(tmp_path / "fc.bin")])
    groups = fwsim.group_messages(fwsim.decode(CB, sim).messages)
    values = []
    for g in groups:
        assert len(g) == P and len({m.symbols for m in g}) == 1, g  # mode 1: the same on every LED
        c = g[0].content
        assert c.kind == "value1", c
        values.append((c.sensor, c.axis, c.value))
    # accelerometer x, y, z in mG * g0 / 1000
    want = [("accelerometer", "x", 100 * 9.80665e-3), ("accelerometer", "y", -200 * 9.80665e-3),
            ("accelerometer", "z", 1000 * 9.80665e-3)]
    assert [(s, a) for s, a, _ in values[:3]] == [(s, a) for s, a, _ in want], values
    for (_, _, v), (_, _, w) in zip(values, want):
        assert abs(v - w) <= half_unit(w) * (1 + 1e-6), values


# ---- issue 15: the real ArduSub log on UART1, a second vehicle, STATUS counters, dark LEDs ----

def tlog_records(path):
    """(t_us from the first record, frame bytes) of a .tlog (8-byte big-endian µs timestamps)."""
    data = path.read_bytes()
    out, i, t0 = [], 0, None
    while i + 9 < len(data):
        t = int.from_bytes(data[i:i + 8], "big")
        j = i + 8
        n = 12 + data[j + 1] + (13 if data[j + 2] & 1 else 0) if data[j] == 0xFD else 8 + data[j + 1]
        t0 = t if t0 is None else t0
        out.append((t - t0, data[j:j + n]))
        i = j + n
    return out


def by_led(group):
    return {m.leds[0]: m for m in group}


def test_real_log_second_vehicle_status_and_unknown_battery(tmp_path):
    """8 s of the real ArduSub log (from its 3rd second on: the first two carry the parameter download
    at ~28 KB/s, beyond 57600 baud; then ~4.4 KB/s) at its own pace on UART1 (every frame, unknown
    ones up to 253 payload bytes among them), with a second vehicle (sysid 2, an
    ArduPilot heartbeat, ATTITUDE 2.0 rad, SYS_STATUS 99 V) mixed in every second. Mode 2, 1 s,
    flight controller: attitude and altitude come from vehicle 1 only; battery_remaining is -1 in
    every message of the log, so the battery's LED 3 stays dark (the old firmware sent 0 %);
    STATUS counts like the native parser on the same bytes and names the lock (1, 1)."""
    import json
    import subprocess

    from npulse.protocol.hostlink import Cmd, FrameReader, encode_frame

    fwsim.make("firmware-mavlink-replay")
    recs = tlog_records(ROOT / "tests" / "data" / "mavlink" / "ardusub_rov_real.tlog")
    other = mavlink2.MAVLink(None, srcSystem=2, srcComponent=1)
    chunks, fed = [], b""
    t_query = 8_400_000  # the last chunk (7.0 s) takes ~0.8 s at 57600 baud
    for sec in range(8):
        b = b"".join(f for t, f in recs if (sec + 3) * 1_000_000 <= t < (sec + 4) * 1_000_000)
        b += other.heartbeat_encode(2, 3, 0, 0, 4).pack(other)
        b += other.attitude_encode(sec, 2.0, 2.0, 2.0, 0, 0, 0).pack(other)
        b += other.sys_status_encode(0, 0, 0, 0, 32000, 500, 55, 0, 0, 0, 0, 0, 0).pack(other)
        chunks.append((sec * 1_000_000 + 1000, b))
        fed += b
    (tmp_path / "fc.bin").write_bytes(fwsim.timed_chunks(chunks))
    (tmp_path / "u0.bin").write_bytes(fwsim.timed_chunks([(t_query, encode_frame(Cmd.QUERY_STATUS, 7))]))
    script = fwsim.script_bytes(fwsim.rec_online(2, 1000, 2))  # mode 2, 1 s, flight controller
    sim = fwsim.run_harness(tmp_path, 8_600_000, eeprom=script,
                            extra=["--uart1-timed", str(tmp_path / "fc.bin"), "--uart0-timed", str(tmp_path / "u0.bin"),
                                   "--uart0-out", str(tmp_path / "u0out.bin")])
    fed_n = [int(x) for x in re.findall(r"uart1 fed (\d+)/", sim.stderr)]
    assert fed_n and fed_n[0] == len(fed), sim.stderr  # everything went in before the end
    groups = fwsim.group_messages(fwsim.decode(CB, sim).messages)
    seen = {}
    for g in groups:
        assert all(m.status == "ok" for m in g), g
        leds = by_led(g)
        assert 3 in leds and leds[3].content.kind == "sensor", g
        seen.setdefault(leds[3].content.sensor, []).append({k: m.content.value for k, m in leds.items() if k < 3})
    assert {"attitude", "battery", "altitude"} <= set(seen), seen
    for vals in seen["attitude"]:
        assert sorted(vals) == [0, 1, 2] and abs(vals[0]) < 0.2 and abs(vals[1]) < 0.2, vals  # not 2.0
    for vals in seen["battery"]:
        assert sorted(vals) == [0, 1], vals  # LED 3 (remaining) dark
        assert abs(vals[0] - 16.2) < 0.2, vals  # vehicle 1's 16.2 V, not vehicle 2's 32 V
    # STATUS right after the last chunk: the same counts as the native parser over those bytes
    st = [f for f in FrameReader().feed((tmp_path / "u0out.bin").read_bytes()) if f.type == Cmd.STATUS]
    assert len(st) == 1
    s = st[0].body
    (tmp_path / "fed.bin").write_bytes(fed)
    r = subprocess.run([str(ROOT / "build" / "firmware-native" / "mavlink_replay"), str(tmp_path / "fed.bin")],
                       capture_output=True, text=True, timeout=60)
    native = json.loads(r.stdout)
    assert (s["mavlink_ok"], s["mav_unknown"], s["mav_bad_crc"], s["mav_garbage"], s["mav_filtered"]) == (
        native["frames"], native["unknown"], native["bad_crc"], native["garbage"], native["filtered"])
    assert native["bad_crc"] == 0 and native["unknown"] > 500 and native["filtered"] >= 3 * 8
    assert (s["fc_sysid"], s["fc_compid"], s["fc_link"]) == (1, 1, 1)
    assert s["mav_overrun"] == 0


def test_uart1_overrun_counted(tmp_path):
    """A main loop slower than UART1's input (a test build that waits 15 ms per pass,
    -DNPULSE_SLOW_LOOP_US=15000: 32 bytes per pass, ~2 kB/s, from the 511-byte receive ring, issue
    14) loses bytes in the tlog's bursts: STATUS counts the bytes lost to the full ring (mav_overrun)
    and the frames broken by the loss, apart from unknown ones; the normal build on the same input
    counts no overrun."""
    from npulse.protocol.hostlink import Cmd, FrameReader, encode_frame

    fwsim.make("firmware", "FW_BUILD=build/firmware-slowloop", "FW_DEFINES=-DNPULSE_SLOW_LOOP_US=15000")
    recs = tlog_records(ROOT / "tests" / "data" / "mavlink" / "ardusub_rov_real.tlog")
    chunks = [(sec * 1_000_000 + 1000, b"".join(f for t, f in recs if (sec + 3) * 1e6 <= t < (sec + 4) * 1e6))
              for sec in range(3)]
    (tmp_path / "fc.bin").write_bytes(fwsim.timed_chunks(chunks))
    (tmp_path / "u0.bin").write_bytes(fwsim.timed_chunks([(3_900_000, encode_frame(Cmd.QUERY_STATUS, 1))]))
    got = {}
    for name, elf in (("slow", ROOT / "build" / "firmware-slowloop" / "npulse_tx.elf"), ("normal", fwsim.ELF)):
        sim = fwsim.run_harness(tmp_path, 4_200_000, eeprom=fwsim.script_bytes(b""), elf=elf,
                                extra=["--uart1-timed", str(tmp_path / "fc.bin"), "--uart0-timed",
                                       str(tmp_path / "u0.bin"), "--uart0-out", str(tmp_path / "u0out.bin")])
        st = [f for f in FrameReader().feed((tmp_path / "u0out.bin").read_bytes()) if f.type == Cmd.STATUS]
        assert len(st) == 1, sim.stderr
        got[name] = st[0].body
    assert got["normal"]["mav_overrun"] == 0 and got["normal"]["mav_bad_crc"] == 0
    assert got["slow"]["mav_overrun"] > 10
    assert got["slow"]["mavlink_ok"] < got["normal"]["mavlink_ok"]
    assert got["slow"]["mav_bad_crc"] + got["slow"]["mav_garbage"] > 0  # frames broken by the loss
