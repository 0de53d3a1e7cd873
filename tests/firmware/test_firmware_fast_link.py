"""The fast link in the real firmware ELF (issue 14, item 3): SET_TIMING with 10 µs resolution.
The firmware needs 150 µs per LED event (SPEC.md Sect. 6), so t_p = 100 µs (50 µs halves) is
answered BAD_VALUE, and the fastest it runs, t_p = 300 µs (codebooks/fast/paper-90-tp300us.yaml),
is sent over the host link, then mode-2 values,
raw symbols and predefined messages, while UART0 (host link, 115200) carries host frames, bad-CRC
frames and garbage at full line rate and UART1 (MAVLink, 57600) carries random bytes at full line
rate from boot on. Every LED edge must be within 1 µs of the Python timeline of the same
transmissions on the fast codebook, the protocol decoder must read them back, and STATUS must count
no late interrupt."""

from __future__ import annotations

import random

import pytest

import fwsim
from fwsim import ROOT

from npulse.protocol import messages
from npulse.protocol.codebook import load_codebook
from npulse.protocol.hostlink import (Cmd, FrameReader, Result, encode_frame, firmware_timing_problem,
                                      set_timing_fields)
from npulse.protocol.messages import Transmission
from npulse.protocol.timeline import build_timeline

_missing = fwsim.toolchain_missing()
pytestmark = pytest.mark.skipif(_missing is not None, reason=f"AVR toolchain: {_missing}")

FAST = load_codebook(ROOT / "codebooks" / "fast" / "paper-90-tp300us.yaml")
TP100 = load_codebook(ROOT / "codebooks" / "fast" / "paper-90-tp100us.yaml")
P = FAST.link.leds
IDX = FAST.index_of
EMPTY_SCRIPT = fwsim.script_bytes(b"")
TOL_US = 1.0  # issue 14: edges within 1 µs of the Python timeline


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


def test_firmware_timing_rule_on_the_fast_codebooks():
    ok = {f.name: firmware_timing_problem(load_codebook(f).link.pulse_period_us, load_codebook(f).link.pulse_on_us)
          for f in sorted((ROOT / "codebooks" / "fast").glob("*.yaml"))}
    assert [k for k, v in ok.items() if v is None] == ["paper-90-tp1000us.yaml", "paper-90-tp300us.yaml",
                                                       "paper-90-tp500us.yaml"], ok
    assert "multiples of 10" in ok["paper-90-tp250us.yaml"]  # 125 µs halves
    assert "gcd" in ok["paper-90-tp100us.yaml"]  # 50 µs halves
    assert firmware_timing_problem(2300, 1150) is None  # 10 µs resolution (the old grid was 100 µs)
    assert "gcd" in firmware_timing_problem(200, 100)  # keeps up only while the UARTs are idle
    assert "multiples of 10" in firmware_timing_problem(2005, 1000)
    assert "gcd" in firmware_timing_problem(2000, 1020)  # ON 1020 / OFF 980: gcd 20 µs


def test_tp300us_edges_within_1us_with_host_link_and_mavlink_busy(tmp_path):
    rnd = random.Random(14)
    cmds = [encode_frame(Cmd.SET_TIMING, 1, **set_timing_fields(FAST.link, 3000)),
            encode_frame(Cmd.SET_TIMING, 6, **set_timing_fields(TP100.link, 3000)),  # rejected, no effect
            encode_frame(Cmd.SET_MODE, 2, mode=2, scheme=0),
            encode_frame(Cmd.SEND_VALUE3, 3, sensor=2, x=0.37, y=-1.25, z=9.81),
            encode_frame(Cmd.SEND_SYMBOLS, 4, led_mask=0b1011, count=4,
                         symbols=[IDX["Z"], IDX["0"], IDX["LED_1"], IDX["Y"]]),
            encode_frame(Cmd.SEND_PREDEFINED, 5, mode=2, count=4,
                         symbols=[IDX["LOW_BATTERY"], IDX["GPS_FIX_ACQUIRED"], IDX["LANDED"], IDX["ARMED"]])]
    txs = [messages.mode2_values(FAST, 2, {"x": 0.37, "y": -1.25, "z": 9.81}),
           Transmission(tuple(("Z", "0", "LED_1", "Y") if k in (0, 1, 3) else () for k in range(P))),
           messages.offline(FAST, ["Low battery", "GPS fix acquired", "Landed", "Armed"], 2)]
    tl = build_timeline(FAST, txs)
    t_us = tl.end_us + 80_000
    head = b"".join(cmds)
    stream = head + busy_host_stream(rnd, int(t_us * 11.6e-3), 10)
    (tmp_path / "u0.bin").write_bytes(stream)
    (tmp_path / "u1.bin").write_bytes(rnd.randbytes(int(t_us * 5.8e-3)))
    sim = fwsim.run_harness(tmp_path, t_us, eeprom=EMPTY_SCRIPT,
                            extra=["--uart0", str(tmp_path / "u0.bin"), "--uart0-out", str(tmp_path / "u0out.bin"),
                                   "--uart1", str(tmp_path / "u1.bin")])
    import re

    fed = [int(m) for m in re.findall(r"uart\d fed (\d+)/", sim.stderr)]
    rates = [float(m) for m in re.findall(r"\((\d+) B/s", sim.stderr)]
    assert len(fed) == 2 and min(fed) > 1000 and rates[0] > 9000 and rates[1] > 4500, sim.stderr
    frames = FrameReader().feed((tmp_path / "u0out.bin").read_bytes())
    acks = [(f.body["type"], f.seq, f.body["result"]) for f in frames if f.type == Cmd.ACK]
    assert acks[:6] == [(5, 1, Result.OK), (5, 6, Result.BAD_VALUE), (1, 2, Result.OK), (4, 3, Result.OK),
                        (7, 4, Result.OK), (2, 5, Result.OK)], acks[:6]
    worst = fwsim.compare_edges(sim.per_led, list(tl.edges), TOL_US)
    assert worst <= TOL_US, f"worst edge deviation {worst} µs"
    st = [f for f in frames if f.type == Cmd.STATUS]
    assert st and st[-1].body["late_aborts"] == 0 and st[-1].body["transmissions"] == 3, st[-1].body
    groups = fwsim.group_messages(fwsim.decode(FAST, sim).messages)
    assert len(groups) == 3 and all(m.status == "ok" for g in (groups[0], groups[2]) for m in g), groups
    assert sorted(m.leds[0] for m in groups[0]) == [0, 1, 2, 3]
    assert {(m.leds, m.symbols) for m in groups[1]} == {((k,), ("Z", "0", "LED_1", "Y")) for k in (0, 1, 3)}
    assert sorted(m.content.text for m in groups[2]) == sorted(
        ["Low battery", "GPS fix acquired", "Landed", "Armed"])
