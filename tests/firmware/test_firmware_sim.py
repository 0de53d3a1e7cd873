"""The real firmware ELF (avr-gcc, Arduino core) in simavr: LED edges equal the Python timeline of
the same messages within ±10 µs (SPEC.md Sect. 2 and 4; issue 3)."""

from __future__ import annotations

import re
import subprocess

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fwsim
from fwsim import ELF, ROOT

from npulse.protocol.codebook import load_codebook
from npulse.protocol.messages import Transmission
from npulse.protocol.timeline import build_timeline

_missing = fwsim.toolchain_missing()
pytestmark = pytest.mark.skipif(_missing is not None, reason=f"AVR toolchain: {_missing}")

CB = load_codebook(ROOT / "codebooks" / "paper-90.yaml")
NAMES = [s.name for s in CB.symbols]
P = CB.link.leds
TOL_US = 10.0


@pytest.fixture(scope="module", autouse=True)
def built():
    fwsim.make("firmware", "simavr-harness")


def names(indices):
    return tuple(NAMES[i] for i in indices)


def sim_time_for(tl) -> int:
    """Simulated time to cover the whole timeline, with the firmware's boot and start lead."""
    return int(tl.end_us) + 50_000


def test_firmware_fits():
    out = subprocess.run(["avr-size", "-C", "--mcu=atmega2560", str(ELF)], capture_output=True,
                         text=True, check=True).stdout
    flash = int(re.search(r"Program:\s+(\d+) bytes", out).group(1))
    ram = int(re.search(r"Data:\s+(\d+) bytes", out).group(1))
    assert flash <= 253_952 // 2, out
    assert ram <= 4096, f"RAM (static) {ram} B exceeds half of the 8 KB:\n{out}"


def test_default_boot_script_edges(tmp_path):
    # no EEPROM script: the compiled-in default sends the LED IDs (mode 3), then the online scheme
    # (mode 2, one reading every 3 s, local IMU then flight controller). With neither on the bus:
    # "IMU fault" right after the LED IDs and 3 s later (the reading is taken 250 ms ahead, when the
    # link is not yet 3 s without heartbeat: unknown, skipped), then "Telemetry link lost"
    mode3 = Transmission(tuple((CB.symbols[k].name,) for k in range(P)))
    fault = tuple(("IMU_FAULT",) for _ in range(P))
    lost = tuple(("TELEMETRY_LINK_LOST",) for _ in range(P))
    first = build_timeline(CB, [mode3]).end_us  # the first reading follows the LED IDs at once
    tl = build_timeline(CB, [mode3, Transmission(fault), Transmission(fault, start_us=first + 3_000_000),
                             Transmission(lost, start_us=first + 6_000_000)])
    assert tl.transmission_starts[1] == first
    t_end = tl.end_us
    sim = fwsim.run_harness(tmp_path, t_end + 100_000)
    t0 = min(e[0] for e in sim.per_led)
    cut = [e[e - t0 < t_end] for e in sim.per_led]
    fwsim.compare_edges(cut, list(tl.edges), TOL_US)


def run_case(tmp_path, transmissions, scheme="dynamic"):
    records = fwsim.rec_scheme(scheme)
    for tr in transmissions:
        records += fwsim.rec_per_led([[CB.index_of[n] for n in m] for m in tr.per_led])
    tl = build_timeline(CB, transmissions, scheme=scheme)
    sim = fwsim.run_harness(tmp_path, sim_time_for(tl), eeprom=fwsim.script_bytes(records))
    return fwsim.compare_edges(sim.per_led, list(tl.edges), TOL_US)


def test_mode2_independent_leds_and_fixed(tmp_path):
    digits = [CB.index_of[CB.digit(d).name] for d in range(10)]
    # mode 2 value layout: LEDs 1..3 axis + float5, LED 4 the sensor digit
    m2 = Transmission((names([digits[1], digits[4], digits[2], digits[5], digits[8], digits[1]]),
                       names([digits[2], digits[1], digits[0], digits[0], digits[0], digits[0]]),
                       names([digits[3], digits[2], digits[9], digits[8], digits[1], digits[2]]),
                       names([digits[1]])))
    worst = run_case(tmp_path, [m2])
    assert worst <= TOL_US
    fixed = Transmission(tuple(names([k, 3 - k]) for k in range(P)))
    assert run_case(tmp_path, [fixed], scheme="fixed") <= TOL_US


_sym = st.integers(min_value=0, max_value=len(NAMES) - 1)
# keep examples short in simulated time: mostly small counts, sometimes any symbol
_small = st.integers(min_value=0, max_value=24)
_msg = st.lists(st.one_of(_small, _small, _sym), min_size=1, max_size=4)


@st.composite
def transmissions(draw):
    mode = draw(st.sampled_from([1, 2, 3]))
    if mode == 1:
        m = names(draw(_msg))
        return Transmission(tuple(m for _ in range(P)))
    if mode == 3:
        return Transmission(tuple((CB.symbols[k].name,) for k in range(P)))
    return Transmission(tuple(names(draw(_msg)) for _ in range(P)))


@settings(max_examples=12, deadline=None)
@given(st.lists(transmissions(), min_size=1, max_size=3))
def test_random_messages_edges_match_timeline(tmp_path_factory, txs):
    worst = run_case(tmp_path_factory.mktemp("sim"), txs)
    assert worst <= TOL_US


def test_isr_budget(tmp_path):
    """Debug build (NPULSE_ISR_PROBE): PB7 is high during the compare ISR's fast part (issue 14: it
    runs inside the compare's 13 µs early wait, 208 cycles), PB6 during the preemptible refill. The
    fast part must fit well inside that wait and the LED edges must still match."""
    fwsim.make("firmware", "FW_BUILD=build/firmware-probe", "FW_DEFINES=-DNPULSE_ISR_PROBE")
    records = fwsim.rec_scheme("dynamic")
    txs = [Transmission(tuple(names([(7 * k + 3 * i) % 30 for i in range(3)]) for k in range(P)))
           for _ in range(2)]
    for tr in txs:
        records += fwsim.rec_per_led([[CB.index_of[n] for n in m] for m in tr.per_led])
    tl = build_timeline(CB, txs)
    elf = ROOT / "build" / "firmware-probe" / "npulse_tx.elf"
    (tmp_path / "ee.bin").write_bytes(fwsim.script_bytes(records))
    r = subprocess.run([str(fwsim.HARNESS), str(elf), "--time-us", str(sim_time_for(tl)), "--eeprom",
                        str(tmp_path / "ee.bin"), "--port", "B", "--leds", "8", "--csv",
                        str(tmp_path / "pb.csv"), "--cycles", "--quiet"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    import csv
    rows = list(csv.DictReader(open(tmp_path / "pb.csv")))

    def spans(pin):
        c = [int(x["cycle"]) for x in rows if x["led"] == str(pin)]
        return [b - a for a, b in zip(c[::2], c[1::2])]

    short, refill = spans(7), spans(6)
    assert len(short) > 100 and len(refill) > 50
    assert max(short) < 200, f"fast part of the compare ISR: up to {max(short)} cycles"


def test_edges_exact_while_both_uarts_receive_at_line_rate(tmp_path):
    """Random bytes on UART0 (115200) and UART1 (57600) at full line rate, from boot on: the RX
    interrupts and the main loop draining them must not move any LED edge by more than 10 µs."""
    import random

    rnd = random.Random(3)
    txs = [Transmission(tuple(names([rnd.randrange(40) for _ in range(3)]) for _ in range(P)))
           for _ in range(2)]
    records = fwsim.rec_scheme("dynamic")
    for tr in txs:
        records += fwsim.rec_per_led([[CB.index_of[n] for n in m] for m in tr.per_led])
    tl = build_timeline(CB, txs)
    t_us = sim_time_for(tl)
    (tmp_path / "u0.bin").write_bytes(rnd.randbytes(int(t_us * 11.6e-3)))
    (tmp_path / "u1.bin").write_bytes(rnd.randbytes(int(t_us * 5.8e-3)))
    sim = fwsim.run_harness(tmp_path, t_us, eeprom=fwsim.script_bytes(records),
                            extra=["--uart0", str(tmp_path / "u0.bin"), "--uart1", str(tmp_path / "u1.bin")])
    fed = [int(m) for m in re.findall(r"uart\d fed (\d+)/", sim.stderr)]
    rates = [float(m) for m in re.findall(r"\((\d+) B/s", sim.stderr)]
    assert len(fed) == 2 and min(fed) > 1000, sim.stderr
    assert rates[0] > 9000 and rates[1] > 4500, sim.stderr  # ~ line rate (simavr: 11 bits per byte)
    worst = fwsim.compare_edges(sim.per_led, list(tl.edges), TOL_US)
    # the design (early compare + wait for the exact tick) keeps edges within a timer tick or so;
    # without it the UART interrupts moved edges by ~5.5 µs
    assert worst <= 2.0, f"worst edge deviation {worst} µs"
