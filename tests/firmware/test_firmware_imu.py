"""The online scheme with the emulated ICM-20948 (harness --icm): values set in the emulated IMU come
out of the LED edges, decoded by the protocol's reference decoder; a missing IMU gives "IMU fault";
the readings are one period (3 s) apart, and their edges follow the Python timeline. The default
script (no EEPROM) is used where the flight-controller readings (which come after the three IMU
readings) do not matter."""

from __future__ import annotations

import math

import pytest

import fwsim
from fwsim import ROOT

from npulse.protocol import float5
from npulse.protocol.codebook import load_codebook
from npulse.protocol.messages import Transmission
from npulse.protocol.timeline import build_timeline

_missing = fwsim.toolchain_missing()
pytestmark = pytest.mark.skipif(_missing is not None, reason=f"AVR toolchain: {_missing}")

CB = load_codebook(ROOT / "codebooks" / "paper-90.yaml")
P = CB.link.leds
G = 9.80665
ACCEL_LSB = G / 8192            # +/-4 g
GYRO_LSB = math.pi / 180 / 65.5  # +/-500 dps
MAG_LSB = 0.15


@pytest.fixture(scope="module", autouse=True)
def built():
    fwsim.make("firmware", "simavr-harness")


def half_unit(x: float) -> float:
    """Float5 precision at x: half a unit of the last mantissa digit."""
    if x == 0:
        return 0.0
    return 0.005 * 10 ** math.floor(math.log10(abs(x)) + 1e-12)


def mode2_values(group):
    """{sensor: (x, y, z)} from one decoded mode-2 transmission (4 LED messages)."""
    by_led = {m.leds[0]: m for m in group}
    assert sorted(by_led) == list(range(P)), group
    assert all(m.status == "ok" and m.agree == m.copies == CB.link.redundancy for m in group), group
    sensor = by_led[3].content
    assert sensor.kind == "sensor", sensor
    vals = []
    for led, axis in zip(range(3), "xyz"):
        c = by_led[led].content
        assert c.kind == "value2" and c.axis == axis, c
        vals.append(c.value)
    return sensor.sensor, tuple(vals)


def test_imu_values_come_out_of_the_leds(tmp_path):
    accel = (0.31, -2.5, 9.81)
    gyro = (0.125, -0.5, 1.75)
    mag = (21.0, -33.3, 48.6)
    t_us = 7_000_000
    sim = fwsim.run_harness(tmp_path, t_us, extra=[
        "--icm", "--icm-accel", ",".join(map(str, accel)), "--icm-gyro", ",".join(map(str, gyro)),
        "--icm-mag", ",".join(map(str, mag))])
    groups = fwsim.group_messages(fwsim.decode(CB, sim).messages)
    # LED IDs (mode 3), then accelerometer, gyroscope, magnetometer, one per 3 s
    assert [m.content.led_id for m in groups[0]] == [1, 2, 3, 4]
    got = [mode2_values(g) for g in groups[1:4]]
    assert [s for s, _ in got] == ["accelerometer", "gyroscope", "magnetometer"]
    for (name, values), want, lsb in zip(got, (accel, gyro, mag), (ACCEL_LSB, GYRO_LSB, MAG_LSB)):
        for v, w in zip(values, want):
            assert abs(v - w) <= half_unit(w) + lsb, (name, values, want)
    starts = [g[0].start_us for g in groups]
    assert starts[2] - starts[1] == pytest.approx(3_000_000, abs=2)
    assert starts[3] - starts[2] == pytest.approx(3_000_000, abs=2)

    # the same transmissions through the Python timeline: every edge within 10 µs
    per = [tuple(tuple(m.symbols) for m in sorted(g, key=lambda m: m.leds)) for g in groups[:4]]
    t0 = starts[0]
    txs = [Transmission(per[0])] + [Transmission(p, start_us=s - t0) for p, s in zip(per[1:], starts[1:])]
    tl = build_timeline(CB, txs)
    assert tl.transmission_starts[1] == starts[1] - t0  # the first reading right after the LED IDs
    cut = tl.transmission_starts[3] + 1_000_000
    sim_cut = [e[e - sim.per_led[0][0] < cut] for e in sim.per_led]
    worst = fwsim.compare_edges(sim_cut, [w[w < cut] for w in tl.edges], 10.0)
    assert worst <= 2.0, worst  # I2C traffic during the transmissions costs no accuracy


# LED IDs, then online readings from the local IMU only (mode 2, 3 s)
IMU_ONLY = fwsim.script_bytes(bytes([fwsim.REC_MODE3]) + fwsim.rec_online(2, 3000, 1))


def test_missing_or_failing_imu_sends_imu_fault(tmp_path):
    # absent from boot, plugged in at 4 s: faults until the driver's retry finds it
    sim = fwsim.run_harness(tmp_path, 11_500_000, eeprom=IMU_ONLY, extra=[
        "--icm", "--icm-off-at-us", "1", "--icm-on-at-us", "4000000", "--icm-accel", "1,2,3"])
    groups = fwsim.group_messages(fwsim.decode(CB, sim).messages)
    kinds = []
    for g in groups[1:]:
        if all(m.content.kind == "predefined" for m in g):
            assert {m.content.text for m in g} == {"IMU fault"} and len(g) == P
            kinds.append("fault")
        else:
            kinds.append(mode2_values(g)[0])
    assert kinds[:4] == ["fault", "fault", "accelerometer", "gyroscope"], kinds


def test_imu_stops_answering(tmp_path):
    sim = fwsim.run_harness(tmp_path, 7_000_000, eeprom=IMU_ONLY,
                            extra=["--icm", "--icm-off-at-us", "2000000"])
    groups = fwsim.group_messages(fwsim.decode(CB, sim).messages)
    first = mode2_values(groups[1])
    assert first[0] == "accelerometer" and abs(first[1][2] - G) <= half_unit(G) + ACCEL_LSB
    assert all(m.content.kind == "predefined" and m.content.text == "IMU fault" for m in groups[2])
    assert all(m.content.kind == "predefined" and m.content.text == "IMU fault" for m in groups[3])


def test_edges_exact_with_i2c_and_both_uarts_busy(tmp_path):
    """Stress build (-DNPULSE_I2C_STRESS: the main loop reads the IMU over I2C all the time) with random
    bytes on both UARTs at line rate: the LED edges still follow the Python timeline."""
    import random
    import re

    fwsim.make("firmware", "FW_BUILD=build/firmware-stress", "FW_DEFINES=-DNPULSE_I2C_STRESS")
    rnd = random.Random(11)
    names = [s.name for s in CB.symbols]
    txs = [Transmission(tuple(tuple(names[rnd.randrange(40)] for _ in range(3)) for _ in range(P)))
           for _ in range(2)]
    records = fwsim.rec_scheme("dynamic")
    for tr in txs:
        records += fwsim.rec_per_led([[CB.index_of[n] for n in m] for m in tr.per_led])
    tl = build_timeline(CB, txs)
    t_us = int(tl.end_us) + 50_000
    (tmp_path / "u0.bin").write_bytes(rnd.randbytes(int(t_us * 11.6e-3)))
    (tmp_path / "u1.bin").write_bytes(rnd.randbytes(int(t_us * 5.8e-3)))
    elf = ROOT / "build" / "firmware-stress" / "npulse_tx.elf"
    sim = fwsim.run_harness(tmp_path, t_us, eeprom=fwsim.script_bytes(records), elf=elf, extra=[
        "--icm", "--uart0", str(tmp_path / "u0.bin"), "--uart1", str(tmp_path / "u1.bin")])
    reads = int(re.search(r"icm \d+ transactions, (\d+) register reads", sim.stderr).group(1))
    assert reads > t_us / 1000, sim.stderr  # > 1 register read per ms on average: the bus is busy
    worst = fwsim.compare_edges(sim.per_led, list(tl.edges), 10.0)
    assert worst <= 2.0, worst


@pytest.mark.parametrize("addr", [0x68, 0x69])
def test_imu_found_at_either_address(tmp_path, addr):
    """Issue 15.1: AD0 high (0x69, most breakouts) or low (0x68): the driver probes both, the
    readings are values (not "IMU fault"), and STATUS says which address answered."""
    from npulse.protocol.hostlink import Cmd, FrameReader, encode_frame

    (tmp_path / "u0.bin").write_bytes(fwsim.timed_chunks([(3_500_000, encode_frame(Cmd.QUERY_STATUS, 3))]))
    sim = fwsim.run_harness(tmp_path, 4_000_000, eeprom=IMU_ONLY, extra=[
        "--icm", "--icm-addr", hex(addr), "--icm-accel", "1,2,3",
        "--uart0-timed", str(tmp_path / "u0.bin"), "--uart0-out", str(tmp_path / "u0out.bin")])
    groups = fwsim.group_messages(fwsim.decode(CB, sim).messages)
    name, values = mode2_values(groups[1])
    assert name == "accelerometer"
    for v, w in zip(values, (1, 2, 3)):
        assert abs(v - w) <= half_unit(w) + ACCEL_LSB
    st = [f for f in FrameReader().feed((tmp_path / "u0out.bin").read_bytes()) if f.type == Cmd.STATUS]
    assert len(st) == 1 and st[0].body["imu_ok"] == 1 and st[0].body["imu_addr"] == addr, st


def test_i2c_internal_pullups_off(tmp_path):
    """Issue 15.11: Wire.begin() turns on the AVR's internal pull-ups (to 5 V) on SDA/SCL (PD1/PD0);
    the firmware turns them off again (the bus has external pull-ups to 3.3 V), and the IMU still
    answers (STATUS imu_ok)."""
    import re

    from npulse.protocol.hostlink import Cmd, FrameReader, encode_frame

    (tmp_path / "u0.bin").write_bytes(fwsim.timed_chunks([(400_000, encode_frame(Cmd.QUERY_STATUS, 4))]))
    sim = fwsim.run_harness(tmp_path, 600_000, eeprom=IMU_ONLY, extra=[
        "--icm", "--port-state", "D", "--uart0-timed", str(tmp_path / "u0.bin"),
        "--uart0-out", str(tmp_path / "u0out.bin")])
    m = re.search(r"harness: port D PORT=0x([0-9a-f]{2}) DDR=0x([0-9a-f]{2})", sim.stderr)
    assert m, sim.stderr
    assert int(m.group(1), 16) & 0x03 == 0, sim.stderr  # PORTD0/1 low: no internal pull-up
    st = [f for f in FrameReader().feed((tmp_path / "u0out.bin").read_bytes()) if f.type == Cmd.STATUS]
    assert len(st) == 1 and st[0].body["imu_ok"] == 1, st
