"""The fast link in the real firmware ELF (issue 14, item 3): SET_TIMING in whole µs with the edge grid
gcd(t_on, t_off) >= 50 µs (SPEC.md Sect. 6). t_p = 250 µs (codebooks/fast/paper-90-tp250us.yaml, 125 µs
halves: not a multiple of 10 µs) is sent over the host link, then a mode-1 value (all four LEDs
switching together: the generator's worst case), mode-2 values, raw symbols and predefined messages,
while UART0 (host link, 115200) carries host frames, bad-CRC frames and garbage at full line rate and
UART1 (MAVLink, 57600) carries random bytes at full line rate from boot on. Every LED edge must be
within 1 µs of the Python timeline of the same transmissions on the fast codebook, the protocol
decoder must read them back, and STATUS must count no late interrupt. t_p = 100 µs (a 50 µs grid:
codebooks/fast/paper-90-tp100us.yaml, and paper-90-checked-tp100us.yaml in an ELF built with its
tables) runs the same way with random messages on all four LEDs (the firmware's ring of
precomputed port writes, src/scheduler.h), where nothing may be lost either: STATUS mav_overrun 0 and
one ACK per well-formed host frame, in order (the firmware's UART rings, src/byte_ring.h); t_p = 80 µs
(a 40 µs grid) is answered BAD_VALUE."""

from __future__ import annotations

import random
import re

import pytest

import fwsim
from fwsim import ROOT

from npulse.protocol import codegen, messages
from npulse.protocol.codebook import load_codebook
from npulse.protocol.hostlink import (Cmd, FrameReader, Result, encode_frame, firmware_timing_problem,
                                      set_timing_fields)
from npulse.protocol.messages import Transmission
from npulse.protocol.timeline import build_timeline

_missing = fwsim.toolchain_missing()
pytestmark = pytest.mark.skipif(_missing is not None, reason=f"AVR toolchain: {_missing}")

FAST = load_codebook(ROOT / "codebooks" / "fast" / "paper-90-tp250us.yaml")
TP100 = load_codebook(ROOT / "codebooks" / "fast" / "paper-90-tp100us.yaml")
P = FAST.link.leds
IDX = FAST.index_of
EMPTY_SCRIPT = fwsim.script_bytes(b"")
TOL_US = 1.0  # issue 14: edges within 1 µs of the Python timeline
TP80 = dict(set_timing_fields(TP100.link, 3000), pulse_period_us=80, pulse_on_us=40)  # a 40 µs grid: refused


@pytest.fixture(scope="module", autouse=True)
def built():
    fwsim.make("firmware", "simavr-harness")


def busy_host_stream(rnd: random.Random, n_bytes: int, seq0: int) -> bytes:
    """Host-link traffic that changes nothing on the LEDs: SET_MODE 2 dynamic (the mode in force),
    an occasional QUERY_STATUS, bad-CRC frames and garbage, back to back."""
    out = bytearray()
    seq = seq0
    while len(out) < n_bytes:
        seq = (seq + 1) & 0xFF
        k = rnd.randrange(10)
        if k < 4:
            out += encode_frame(Cmd.SET_MODE, seq, mode=2, scheme=0)
        elif k == 4 and rnd.random() < 0.2:
            out += encode_frame(Cmd.QUERY_STATUS, seq)
        elif k < 7:
            b = bytearray(encode_frame(Cmd.SET_MODE, seq, mode=2, scheme=0))
            b[-2] = b[-2] ^ 0x01 or 0x03
            out += b
        else:
            out += bytes(rnd.randrange(1, 256) for _ in range(rnd.randrange(1, 30))) + b"\x00"
    return bytes(out)


def assert_both_uarts_busy(sim) -> None:
    """The harness fed both UARTs (its ``uartN fed K/`` and ``(R B/s`` lines): more than 1,000 bytes
    each, UART0 above 9,000 B/s and UART1 above 4,500 B/s (near their line rates)."""
    fed = [int(m) for m in re.findall(r"uart\d fed (\d+)/", sim.stderr)]
    rates = [float(m) for m in re.findall(r"\((\d+) B/s", sim.stderr)]
    assert len(fed) == 2 and min(fed) > 1000 and rates[0] > 9000 and rates[1] > 4500, sim.stderr


def run_busy(tmp_path, cmds: list[bytes], t_us: int, rnd: random.Random):
    """The firmware for ``t_us`` with ``cmds`` and then random host frames on UART0 and random bytes on
    UART1, both near their line rates (in this order from ``rnd``); returns the run and its UART0 frames."""
    (tmp_path / "u0.bin").write_bytes(b"".join(cmds) + busy_host_stream(rnd, int(t_us * 11.6e-3), 10))
    (tmp_path / "u1.bin").write_bytes(rnd.randbytes(int(t_us * 5.8e-3)))
    sim = fwsim.run_harness(tmp_path, t_us, eeprom=EMPTY_SCRIPT,
                            extra=["--uart0", str(tmp_path / "u0.bin"), "--uart0-out", str(tmp_path / "u0out.bin"),
                                   "--uart1", str(tmp_path / "u1.bin")])
    return sim, FrameReader().feed((tmp_path / "u0out.bin").read_bytes())


def test_firmware_timing_rule_on_the_fast_codebooks():
    links = {f.name: load_codebook(f).link for f in sorted((ROOT / "codebooks" / "fast").glob("*.yaml"))}
    ok = {k: firmware_timing_problem(v.pulse_period_us, v.pulse_on_us) for k, v in links.items()}
    assert "paper-90-tp100us.yaml" in ok and "paper-90-checked-tp100us.yaml" in ok
    assert all(v is None for v in ok.values()), ok  # every fast codebook runs on the firmware
    assert firmware_timing_problem(2300, 1150) is None
    assert firmware_timing_problem(250, 125) is None  # 1 µs resolution (the wire's unit)
    assert firmware_timing_problem(100, 50) is None  # grid 50 µs: the limit
    assert firmware_timing_problem(160, 80) is None
    assert "grid" in firmware_timing_problem(80, 40)
    assert "grid" in firmware_timing_problem(2005, 1000)
    assert "grid" in firmware_timing_problem(2000, 1020)  # ON 1020 / OFF 980: grid 20 µs


def test_tp250us_edges_within_1us_with_host_link_and_mavlink_busy(tmp_path):
    rnd = random.Random(14)
    cmds = [encode_frame(Cmd.SET_TIMING, 1, **set_timing_fields(FAST.link, 3000)),
            encode_frame(Cmd.SET_TIMING, 6, **TP80),  # rejected, no effect
            encode_frame(Cmd.SET_MODE, 7, mode=1, scheme=0),
            encode_frame(Cmd.SEND_VALUE1, 8, sensor=1, axis=3, value=-1.375),
            encode_frame(Cmd.SET_MODE, 2, mode=2, scheme=0),
            encode_frame(Cmd.SEND_VALUE3, 3, sensor=2, x=0.37, y=-1.25, z=9.81),
            encode_frame(Cmd.SEND_SYMBOLS, 4, led_mask=0b1011, count=4,
                         symbols=[IDX["Z"], IDX["0"], IDX["LED_1"], IDX["Y"]]),
            encode_frame(Cmd.SEND_PREDEFINED, 5, mode=2, count=4,
                         symbols=[IDX["LOW_BATTERY"], IDX["GPS_FIX_ACQUIRED"], IDX["LANDED"], IDX["ARMED"]])]
    txs = [messages.mode1_value(FAST, 1, 3, -1.375),
           messages.mode2_values(FAST, 2, {"x": 0.37, "y": -1.25, "z": 9.81}),
           Transmission(tuple(("Z", "0", "LED_1", "Y") if k in (0, 1, 3) else () for k in range(P))),
           messages.offline(FAST, ["Low battery", "GPS fix acquired", "Landed", "Armed"], 2)]
    tl = build_timeline(FAST, txs)
    t_us = tl.end_us + 80_000
    sim, frames = run_busy(tmp_path, cmds, t_us, rnd)
    assert_both_uarts_busy(sim)
    acks = [(f.body["type"], f.seq, f.body["result"]) for f in frames if f.type == Cmd.ACK]
    assert acks[:8] == [(5, 1, Result.OK), (5, 6, Result.BAD_VALUE), (1, 7, Result.OK), (3, 8, Result.OK),
                        (1, 2, Result.OK), (4, 3, Result.OK), (7, 4, Result.OK), (2, 5, Result.OK)], acks[:8]
    worst = fwsim.compare_edges(sim.per_led, list(tl.edges), TOL_US)
    assert worst <= TOL_US, f"worst edge deviation {worst} µs"
    print(f"t_p 250 us, both UARTs busy: {sum(len(e) for e in tl.edges)} edges, worst deviation {worst} us")
    st = [f for f in frames if f.type == Cmd.STATUS]
    assert st and st[-1].body["late_aborts"] == 0 and st[-1].body["transmissions"] == 4, st[-1].body
    groups = fwsim.group_messages(fwsim.decode(FAST, sim).messages)
    assert len(groups) == 4 and all(m.status == "ok" for g in (groups[0], groups[1], groups[3]) for m in g), groups
    assert {m.symbols for m in groups[0]} == {txs[0].per_led[0]}
    assert sorted(m.leds[0] for m in groups[1]) == [0, 1, 2, 3]
    assert {(m.leds, m.symbols) for m in groups[2]} == {((k,), ("Z", "0", "LED_1", "Y")) for k in (0, 1, 3)}
    assert sorted(m.content.text for m in groups[3]) == sorted(
        ["Low battery", "GPS fix acquired", "Landed", "Armed"])


@pytest.mark.parametrize("name", ["paper-90-tp500us", "paper-90-tp1000us"])
def test_slower_fast_links_edges_within_1us_with_both_uarts_busy(tmp_path, name):
    """t_p 500 µs and 1 ms by SET_TIMING at run time: one mode-2 transmission, both UARTs at line rate."""
    cb = load_codebook(ROOT / "codebooks" / "fast" / f"{name}.yaml")
    rnd = random.Random(1400 + cb.link.pulse_period_us)
    cmds = [encode_frame(Cmd.SET_TIMING, 1, **set_timing_fields(cb.link, 3000)),
            encode_frame(Cmd.SET_MODE, 2, mode=2, scheme=0),
            encode_frame(Cmd.SEND_VALUE3, 3, sensor=4, x=0.125, y=-2.5, z=1.0)]
    tl = build_timeline(cb, [messages.mode2_values(cb, 4, {"x": 0.125, "y": -2.5, "z": 1.0})])
    t_us = tl.end_us + 60_000
    sim, frames = run_busy(tmp_path, cmds, t_us, rnd)
    acks = [(f.body["type"], f.seq, f.body["result"]) for f in frames if f.type == Cmd.ACK]
    assert acks[:3] == [(5, 1, Result.OK), (1, 2, Result.OK), (4, 3, Result.OK)], acks[:3]
    worst = fwsim.compare_edges(sim.per_led, list(tl.edges), TOL_US)
    assert worst <= TOL_US
    print(f"{name}, both UARTs busy: {sum(len(e) for e in tl.edges)} edges, worst deviation {worst} us")
    groups = fwsim.group_messages(fwsim.decode(cb, sim).messages)
    assert len(groups) == 1 and sorted(m.leds[0] for m in groups[0] if m.status == "ok") == [0, 1, 2, 3], groups


def test_tp200us_back_to_back_transmissions_start_on_time(tmp_path):
    """t_p 200 µs (edge grid 100 µs, the firmware's limit; the tp250 codebook with t_p and ON edited):
    two transmissions back to back, both UARTs busy. Before issue 14's fix the second one started
    16.4 ms late: its refill (begin() ~10,000 cycles) outlasted the queued events of the first, and
    the compare armed the idle wake instead of waking again soon (src/scheduler.h kBusyWakeTicks)."""
    text = (ROOT / "codebooks" / "fast" / "paper-90-tp250us.yaml").read_text()
    text = text.replace("pulse_period_us: 250", "pulse_period_us: 200").replace("pulse_on_us: 125", "pulse_on_us: 100")
    text = text.replace("name: paper-90-tp250us", "name: test-tp200us")
    (tmp_path / "tp200.yaml").write_text(text)
    cb = load_codebook(tmp_path / "tp200.yaml")
    assert cb.link.pulse_period_us == 200 and firmware_timing_problem(200, 100) is None
    idx = cb.index_of
    rnd = random.Random(1402)
    cmds = [encode_frame(Cmd.SET_TIMING, 1, **set_timing_fields(cb.link, 3000)),
            encode_frame(Cmd.SET_MODE, 2, mode=2, scheme=0),
            encode_frame(Cmd.SEND_VALUE3, 3, sensor=2, x=0.37, y=-1.25, z=9.81),
            encode_frame(Cmd.SEND_SYMBOLS, 4, led_mask=0b1011, count=4,
                         symbols=[idx["Z"], idx["0"], idx["LED_1"], idx["Y"]])]
    txs = [messages.mode2_values(cb, 2, {"x": 0.37, "y": -1.25, "z": 9.81}),
           Transmission(tuple(("Z", "0", "LED_1", "Y") if k in (0, 1, 3) else () for k in range(P)))]
    tl = build_timeline(cb, txs)
    t_us = tl.end_us + 60_000
    sim, frames = run_busy(tmp_path, cmds, t_us, rnd)
    acks = [(f.body["type"], f.seq, f.body["result"]) for f in frames if f.type == Cmd.ACK]
    assert acks[:4] == [(5, 1, Result.OK), (1, 2, Result.OK), (4, 3, Result.OK), (7, 4, Result.OK)], acks[:4]
    worst = fwsim.compare_edges(sim.per_led, list(tl.edges), TOL_US)
    assert worst <= TOL_US
    print(f"t_p 200 us, both UARTs busy: {sum(len(e) for e in tl.edges)} edges, worst deviation {worst} us")


def run_tp100(tmp_path, cb, elf, seed: int):
    """t_p = 100 µs by SET_TIMING, then four transmissions of random content on all four LEDs (seed
    ``seed``): mode-2 values, raw symbols, a mode-1 value, predefined messages per LED; both UARTs at
    line rate. Returns (worst edge deviation, STATUS body, decoded groups, transmissions, edges)."""
    rnd = random.Random(seed)
    idx = cb.index_of
    assert cb.link.pulse_period_us == 100 and firmware_timing_problem(100, cb.link.pulse_on_us) is None
    v3 = {k: round(rnd.uniform(-50, 50), 3) for k in "xyz"}
    s2, s1, axis = rnd.randint(1, 6), rnd.randint(1, 6), rnd.randint(1, 3)
    v1 = round(rnd.uniform(-500, 500), 2)
    raw = [s.name for s in rnd.sample([s for s in cb.symbols if s.kind == "letter"], 5)]  # a text
    preds = rnd.sample([s for s in cb.symbols if s.kind == "message"], 4)
    cmds = [encode_frame(Cmd.SET_TIMING, 1, **set_timing_fields(cb.link, 3000)),
            encode_frame(Cmd.SET_TIMING, 2, **TP80),  # rejected, no effect
            encode_frame(Cmd.SET_MODE, 3, mode=2, scheme=0),
            encode_frame(Cmd.SEND_VALUE3, 4, sensor=s2, **v3),
            encode_frame(Cmd.SEND_SYMBOLS, 5, led_mask=0b1111, count=len(raw), symbols=[idx[n] for n in raw]),
            encode_frame(Cmd.SEND_VALUE1, 6, sensor=s1, axis=axis, value=v1),
            encode_frame(Cmd.SEND_PREDEFINED, 7, mode=2, count=4, symbols=[idx[p.name] for p in preds])]
    txs = [messages.mode2_values(cb, s2, v3),
           Transmission(tuple(tuple(raw) for _ in range(P))),
           messages.mode1_value(cb, s1, axis, v1),
           messages.offline(cb, [p.text for p in preds], 2)]
    tl = build_timeline(cb, txs)
    busy_until = int(tl.end_us) + 50_000  # the firmware starts ~50 ms after boot: busy to its end
    status_at = busy_until + 50_000  # the backlog of host bytes drains first (nothing is dropped)
    t_us = status_at + 30_000
    host = b"".join(cmds) + busy_host_stream(rnd, int(busy_until * 10.5e-3), 10)  # fed by busy_until
    (tmp_path / "u0.bin").write_bytes(fwsim.timed_chunks([(0, host), (status_at, encode_frame(Cmd.QUERY_STATUS, 250))]))
    (tmp_path / "u1.bin").write_bytes(rnd.randbytes(int(t_us * 5.8e-3)))
    sim = fwsim.run_harness(tmp_path, t_us, eeprom=EMPTY_SCRIPT, elf=elf,
                            extra=["--uart0-timed", str(tmp_path / "u0.bin"), "--uart0-out", str(tmp_path / "u0out.bin"),
                                   "--uart1", str(tmp_path / "u1.bin")])
    assert_both_uarts_busy(sim)
    frames = FrameReader().feed((tmp_path / "u0out.bin").read_bytes())
    acks = [(f.body["type"], f.seq, f.body["result"]) for f in frames if f.type == Cmd.ACK]
    assert acks[:7] == [(5, 1, Result.OK), (5, 2, Result.BAD_VALUE), (1, 3, Result.OK), (4, 4, Result.OK),
                        (7, 5, Result.OK), (3, 6, Result.OK), (2, 7, Result.OK)], acks[:7]
    worst = fwsim.compare_edges(sim.per_led, list(tl.edges), TOL_US)
    st = [f for f in frames if f.type == Cmd.STATUS and f.seq == 250]
    assert st, "no STATUS reply"
    groups = fwsim.group_messages(fwsim.decode(cb, sim).messages)
    # nothing is lost on the host link: every well-formed frame of the stream got its ACK, in order
    # (a QUERY_STATUS its STATUS too), the last QUERY_STATUS included
    sent = [(f.type, f.seq) for f in FrameReader().feed(host)] + [(Cmd.QUERY_STATUS, 250)]
    acked = [(f.body["type"], f.seq) for f in frames if f.type == Cmd.ACK]
    assert acked == sent, f"{len(sent)} well-formed host frames, {len(acked)} ACKs"
    assert len([f for f in frames if f.type == Cmd.STATUS]) == len([1 for t, _ in sent if t == Cmd.QUERY_STATUS])
    assert st[-1].body["frames_ok"] == len(sent), st[-1].body
    return worst, st[-1].body, groups, txs, sum(len(e) for e in tl.edges)


def check_tp100(worst, status, groups, txs):
    assert worst <= TOL_US, f"worst edge deviation {worst} µs"
    assert status["late_aborts"] == 0 and status["transmissions"] == 4, status
    assert status["mav_overrun"] == 0, status  # no MAVLink byte lost (issue 14: 1-4 per run before)
    assert len(groups) == 4 and all(m.status == "ok" for g in groups for m in g), groups
    for g, tx in zip(groups, txs):  # every LED's message read back as sent
        assert sorted((m.leds[0], m.symbols) for m in g) == sorted(
            (k, tuple(syms)) for k, syms in enumerate(tx.per_led) if syms), (g, tx)


@pytest.mark.parametrize("seed", [1410, 1411])
def test_tp100us_random_messages_within_1us_with_both_uarts_busy(tmp_path, seed):
    """codebooks/fast/paper-90-tp100us.yaml on the shipped ELF (`make firmware`), by SET_TIMING."""
    worst, status, groups, txs, n = run_tp100(tmp_path, TP100, fwsim.ELF, seed)
    check_tp100(worst, status, groups, txs)
    print(f"t_p 100 us, seed {seed}, both UARTs busy: {n} edges, worst deviation {worst} us, "
          f"mav_overrun {status['mav_overrun']}, frames_ok {status['frames_ok']}")


TP100_CHECKED_YAML = "codebooks/fast/paper-90-checked-tp100us.yaml"


@pytest.fixture(scope="module")
def checked_tp100_elf():
    """The sketch built with the tables of paper-90-checked-tp100us.yaml (the check symbol is compiled
    in, src/timeline.h check_pulses), in build/checked-tp100-sketch/ (never committed), like
    test_firmware_checked.py's ELF; the Arduino core's objects are copied from `make firmware`'s build."""
    import shutil

    cb = load_codebook(ROOT / TP100_CHECKED_YAML)
    copy = ROOT / "build" / "checked-tp100-sketch"
    with fwsim.build_lock("FW_BUILD=build/firmware-checked-tp100", "firmware"):
        shutil.rmtree(copy, ignore_errors=True)
        shutil.copytree(ROOT / "firmware" / "arduino" / "npulse_tx", copy)
        gen = copy / "src" / "generated"
        (gen / codegen.CPP_HEADER).write_text(codegen.cpp_header(cb, TP100_CHECKED_YAML))
        (gen / codegen.CPP_SOURCE).write_text(codegen.cpp_source(cb, TP100_CHECKED_YAML))
        out = ROOT / "build" / "firmware-checked-tp100"
        if not (out / "core.a").exists():  # the same core, compiled once
            shutil.copytree(ROOT / "build" / "firmware" / "core", out / "core", dirs_exist_ok=True)
            shutil.copy2(ROOT / "build" / "firmware" / "core.a", out / "core.a")
    fwsim.make("firmware", "FW_SKETCH=build/checked-tp100-sketch", "FW_BUILD=build/firmware-checked-tp100")
    elf = ROOT / "build" / "firmware-checked-tp100" / "npulse_tx.elf"
    assert elf.exists()
    return cb, elf


def test_tp100us_checked_random_messages_within_1us_with_both_uarts_busy(tmp_path, checked_tp100_elf):
    """codebooks/fast/paper-90-checked-tp100us.yaml: its ELF sends the check symbol after every copy."""
    cb, elf = checked_tp100_elf
    assert cb.link.check_modulus == 29
    worst, status, groups, txs, n = run_tp100(tmp_path, cb, elf, 1412)
    check_tp100(worst, status, groups, txs)
    print(f"checked t_p 100 us, seed 1412, both UARTs busy: {n} edges, worst deviation {worst} us, "
          f"mav_overrun {status['mav_overrun']}, frames_ok {status['frames_ok']}")
