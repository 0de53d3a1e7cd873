"""MAVLink 2 telemetry on UART1 (made with pymavlink), through the emulated firmware, out of the LED
edges and the protocol's reference decoder: ATTITUDE, battery and altitude values arrive within
Float5 precision; bad-CRC frames and garbage are dropped; no HEARTBEAT for 3 s gives
"Telemetry link lost"."""

from __future__ import annotations

import math
import random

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


def fc_stream(seconds: int, rnd: random.Random) -> list[tuple[int, bytes]]:
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    chunks = []
    for k in range(seconds):
        b = b""
        b += mav.heartbeat_encode(2, 3, 0, 0, 4).pack(mav)  # quadrotor, ArduPilot, active
        b += bytes(rnd.randrange(256) for _ in range(40))  # garbage
        bad = bytearray(mav.attitude_encode(k, 9.0, 9.0, 9.0, 0, 0, 0).pack(mav))
        bad[-1] ^= 0x5A  # bad CRC: must be dropped
        b += bytes(bad)
        b += mav.attitude_encode(k, 0.12, -0.34, 1.57, 0, 0, 0).pack(mav)
        b += mav.sys_status_encode(0, 0, 0, 0, 12600, 1530, 87, 0, 0, 0, 0, 0, 0).pack(mav)
        b += mav.global_position_int_encode(k, 0, 0, 123450, 45670, 0, 0, -250, 0).pack(mav)
        b += mav.scaled_imu_encode(k, 100, -200, 1000, 10, 20, -30, 250, -120, 400).pack(mav)
        b += bytes(rnd.randrange(256) for _ in range(40))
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
