"""The checked firmware ELF in simavr (issue 13): the sketch built with the tables of
codebooks/paper-90-checked.yaml (avr-gcc, Arduino core, the same sources) sends every message with
its check symbol — q_d = 17 for messages with a digit, q = 29 otherwise — and its LED edges equal
the Python timeline of the checked codebook within ±10 µs; the reference decoder reads them back ok.

The shipped firmware is built with paper-90 (no check symbol); this test copies the sketch into
build/checked-sketch/ and writes the checked codebook's generated C++ there (never committed).
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest

import fwsim
from fwsim import ROOT

from npulse.protocol import check, codegen, decoder, messages
from npulse.protocol.codebook import load_codebook
from npulse.protocol.messages import Transmission
from npulse.protocol.timeline import build_timeline

_missing = fwsim.toolchain_missing()
pytestmark = pytest.mark.skipif(_missing is not None, reason=f"AVR toolchain: {_missing}")

YAML = "codebooks/paper-90-checked.yaml"
CB = load_codebook(ROOT / YAML)
RULE = check.rule_of(CB)
SKETCH = ROOT / "firmware" / "arduino" / "npulse_tx"
TOL_US = 10.0


@pytest.fixture(scope="module")
def checked_elf():
    fwsim.make("simavr-harness")
    copy = ROOT / "build" / "checked-sketch"
    shutil.rmtree(copy, ignore_errors=True)
    shutil.copytree(SKETCH, copy)
    gen = copy / "src" / "generated"
    (gen / codegen.CPP_HEADER).write_text(codegen.cpp_header(CB, YAML))
    (gen / codegen.CPP_SOURCE).write_text(codegen.cpp_source(CB, YAML))
    fwsim.make("firmware", "FW_SKETCH=build/checked-sketch", "FW_BUILD=build/firmware-checked")
    elf = ROOT / "build" / "firmware-checked" / "npulse_tx.elf"
    assert elf.exists()
    return elf


def run_case(tmp_path, elf, transmissions, scheme="dynamic"):
    records = fwsim.rec_scheme(scheme)
    for tr in transmissions:
        records += fwsim.rec_per_led([[CB.index_of[n] for n in m] for m in tr.per_led])
    tl = build_timeline(CB, transmissions, scheme=scheme)
    sim = fwsim.run_harness(tmp_path, int(tl.end_us) + 50_000, eeprom=fwsim.script_bytes(records), elf=elf)
    worst = fwsim.compare_edges(sim.per_led, list(tl.edges), TOL_US)
    return tl, sim, worst


def test_checked_elf_edges_match_the_checked_timeline(tmp_path, checked_elf):
    trs = [messages.mode1_value(CB, "gyroscope", "x", 0.258),           # digits: mod 17
           messages.mode3_ids(CB),                                       # LED IDs: mod 29
           messages.mode2_values(CB, "accelerometer", (0.12, -9.81, 0.53)),
           messages.offline(CB, ["Low battery"]),                        # predefined: mod 29
           messages.offline(CB, ["Go"])]                                 # letters: mod 29
    trs = [Transmission(t.per_led) for t in trs]  # back to back (the firmware script has no start times)
    tl, sim, worst = run_case(tmp_path, checked_elf, trs)
    assert worst <= TOL_US
    # every copy carries its check symbol: rising edges = data pulses + check pulses
    moduli = set()
    for tr in trs:
        for names in tr.per_led:
            if names:
                moduli.add(RULE.modulus([CB.symbol(n).pulses for n in names]))
    assert moduli == {17, 29}
    want_rises = sum(CB.symbol(n).pulses for r in tl.copies for n in r.symbols) + sum(
        RULE.check_count([CB.symbol(n).pulses for n in r.symbols]) for r in tl.copies)
    assert sum(len(e) // 2 for e in sim.per_led) == want_rises
    # the reference decoder reads the firmware's edges back: every copy ok, the sent messages
    t0 = min(float(e[0]) for e in sim.per_led if len(e))
    edges = [np.round(e - t0).astype(np.int64) for e in sim.per_led]
    res = decoder.decode_edges(CB, edges, start_us=-10**6)
    assert {c.status for c in res.copies} == {"ok"}
    got = sorted((m.led, m.symbols) for m in res.messages)
    assert got == sorted((led, tuple(n)) for tr in trs for led, n in enumerate(tr.per_led) if n)


def test_checked_elf_fixed_scheme(tmp_path, checked_elf):
    # one frame is max count x t_p = 180 ms: LED IDs only, to keep the simulated time short
    trs = [Transmission(messages.mode3_ids(CB).per_led)]
    _, _, worst = run_case(tmp_path, checked_elf, trs, scheme="fixed")
    assert worst <= TOL_US
