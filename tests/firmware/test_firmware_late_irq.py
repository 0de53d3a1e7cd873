"""A late LED interrupt (issue 15.9) in simavr: the test build -DNPULSE_TEST_IRQ_HOLD holds interrupts
off while PC0 is high, and the harness drives PC0 high for 1.5 ms (--irq-hold-at-us/--irq-hold-us)
in the middle of a transmission. The firmware must see the late edge (from TCNT1), abort that
transmission (LEDs dark at once, nothing more of it), count it in STATUS (late_aborts), and blink the
next transmission exactly as the Python timeline says, G_T or more after the abort. Before the fix the
compare was armed in the past: the LEDs froze for a timer period (32.8 ms) and the rest of the copy
came out late and corrupted, with nothing counted."""

from __future__ import annotations

import random

import numpy as np
import pytest

import fwsim
from fwsim import ROOT

from npulse.protocol.codebook import load_codebook
from npulse.protocol.hostlink import Cmd, FrameReader, encode_frame
from npulse.protocol.messages import Transmission
from npulse.protocol.timeline import build_timeline

_missing = fwsim.toolchain_missing()
pytestmark = pytest.mark.skipif(_missing is not None, reason=f"AVR toolchain: {_missing}")

CB = load_codebook(ROOT / "codebooks" / "paper-90.yaml")
P = CB.link.leds
G_T_US = CB.link.transmission_gap_periods * CB.link.pulse_period_us
ELF = ROOT / "build" / "firmware-irqhold" / "npulse_tx.elf"
SEED = 15
HOLD_US = 1500


@pytest.fixture(scope="module", autouse=True)
def built():
    fwsim.make("simavr-harness", "firmware", "FW_BUILD=build/firmware-irqhold", "FW_DEFINES=-DNPULSE_TEST_IRQ_HOLD")


def test_late_interrupt_aborts_and_recovers(tmp_path):
    rnd = random.Random(SEED)
    msgs = [s.name for s in CB.symbols if s.kind == "letter"]  # text: decodable content
    txs = [Transmission(tuple(tuple(rnd.choice(msgs) for _ in range(4)) for _ in range(P))) for _ in range(2)]
    records = fwsim.rec_scheme("dynamic")
    for tr in txs:
        records += fwsim.rec_per_led([[CB.index_of[n] for n in m] for m in tr.per_led])
    script = fwsim.script_bytes(records)
    tl = build_timeline(CB, txs)
    t_us = int(tl.end_us) + 400_000

    # without the hold: where the first transmission's edges are (emulated µs since reset)
    (tmp_path / "clean").mkdir()
    clean = fwsim.run_harness(tmp_path / "clean", t_us, eeprom=script, elf=ELF)
    fwsim.compare_edges(clean.per_led, list(tl.edges), 10.0)
    hold_at = int(clean.per_led[0][8]) - 300  # in the middle of the first copy of transmission 1

    status_at = t_us - 100_000
    (tmp_path / "u0.bin").write_bytes(fwsim.timed_chunks([(status_at, encode_frame(Cmd.QUERY_STATUS, 7))]))
    sim = fwsim.run_harness(tmp_path, t_us, eeprom=script, elf=ELF, extra=[
        "--irq-hold-at-us", str(hold_at), "--irq-hold-us", str(HOLD_US),
        "--uart0-timed", str(tmp_path / "u0.bin"), "--uart0-out", str(tmp_path / "u0out.bin")])
    frames = FrameReader().feed((tmp_path / "u0out.bin").read_bytes())
    st = [f for f in frames if f.type == Cmd.STATUS]
    assert len(st) == 1 and st[0].seq == 7, frames
    assert st[0].body["late_aborts"] == 1, st[0].body
    assert st[0].body["transmissions"] == 2, st[0].body

    # after the hold: at most the dark write (one falling edge per LED that was ON), then nothing
    # until the second transmission, which starts G_T or more after the abort
    resume = hold_at + HOLD_US
    for led, e in enumerate(sim.per_led):
        before = e[e < hold_at]
        assert np.array_equal(before, clean.per_led[led][:len(before)]), led  # identical up to the hold
    after = [e[e >= resume] for e in sim.per_led]
    starts2 = []
    for led, e in enumerate(after):
        assert len(e), led
        gaps = np.diff(e)
        big = np.flatnonzero(gaps > G_T_US / 2)
        # edges right after the hold (within 100 µs): the held (late) edge itself and the dark write;
        # then the LED is OFF (an even number of edges since reset: it starts OFF)
        first_big = int(big[0]) + 1 if len(big) else 0
        head = e[:first_big]
        assert len(head) <= 2 and (len(head) == 0 or head[-1] - resume <= 100), (led, head[:5] - resume)
        assert (len(sim.per_led[led]) - len(e) + first_big) % 2 == 0, led  # dark
        starts2.append(e[first_big])
    t2 = min(starts2)
    assert t2 - resume >= G_T_US, (t2 - resume, G_T_US)
    # the second transmission: edge for edge the Python timeline of that transmission alone
    tl2 = build_timeline(CB, [txs[1]])
    worst = fwsim.compare_edges([e[e >= t2] for e in sim.per_led], list(tl2.edges), 10.0)
    assert worst <= 2.0, worst

    # the reference decoder: the second transmission ok, nothing wrong reported as ok
    msgs = fwsim.decode(CB, sim).messages
    ok = [m for m in msgs if m.status == "ok"]
    want = {tuple(m) for tr in txs for m in tr.per_led}
    assert all(tuple(m.symbols) in want for m in ok), [m.symbols for m in ok]
    late = [m for m in ok if m.start_us >= t2 - 1000]
    assert sorted((m.leds[0], tuple(m.symbols)) for m in late) == \
        sorted((led, tuple(m)) for led, m in enumerate(txs[1].per_led))
