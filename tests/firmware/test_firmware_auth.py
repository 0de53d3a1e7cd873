"""Authentication (issue 13 item 4) through the real firmware ELF in simavr, built with the tables of
codebooks/paper-90-auth.yaml: the key is set over the host link (SET_AUTH_KEY), the counter starts at
the reservation found in EEPROM, and the LED edges of authenticated messages equal the Python
timeline of protocol/auth.py's signed transmissions; the reference decoder reads them back ok with
the key, ``unauthenticated`` with another key or none; before the key is set the firmware signs with
the all-zero key (a receiver with the real key never reports those ok).

The build: the sketch copied to build/auth-sketch with its generated tables replaced (the shipped
firmware is built with paper-90), `make firmware FW_SKETCH=build/auth-sketch FW_BUILD=build/firmware-auth`.
"""

from __future__ import annotations

import shutil
import struct

import pytest

import fwsim
from fwsim import ROOT

from npulse.protocol import auth, codegen, messages
from npulse.protocol.codebook import load_codebook
from npulse.protocol.decoder import decode_edges
from npulse.protocol.hostlink import Cmd, FrameReader, Result, encode_frame
from npulse.protocol.messages import Transmission
from npulse.protocol.timeline import build_timeline

_missing = fwsim.toolchain_missing()
pytestmark = pytest.mark.skipif(_missing is not None, reason=f"AVR toolchain: {_missing}")

YAML = "codebooks/paper-90-auth.yaml"
CB = load_codebook(ROOT / YAML)
P = CB.link.leds
IDX = CB.index_of
SKETCH = ROOT / "build" / "auth-sketch"
ELF = ROOT / "build" / "firmware-auth" / "npulse_tx.elf"
KEY = bytes.fromhex("5c0ffee0" * 8)
EEPROM_BYTES = 4096
AUTH_BASE = EEPROM_BYTES - 64  # src/auth.h kAuthEepromBytes at the end of the EEPROM
TOL_US = 10.0


def build_auth_firmware() -> None:
    src = ROOT / "firmware" / "arduino" / "npulse_tx"
    if SKETCH.exists():
        shutil.rmtree(SKETCH)
    shutil.copytree(src, SKETCH)
    gen = SKETCH / "src" / "generated"
    (gen / codegen.CPP_HEADER).write_text(codegen.cpp_header(CB, YAML))
    (gen / codegen.CPP_SOURCE).write_text(codegen.cpp_source(CB, YAML))
    fwsim.make("firmware", "simavr-harness", f"FW_SKETCH={SKETCH.relative_to(ROOT)}", "FW_BUILD=build/firmware-auth")


@pytest.fixture(scope="module", autouse=True)
def built():
    build_auth_firmware()


def eeprom_image(reservation: int | None) -> bytes:
    """The empty script (the firmware blinks only what the host sends), erased EEPROM up to the auth
    area, and there slot A = ``reservation`` (None: erased, the counter starts at 0)."""
    img = bytearray(b"\xff" * EEPROM_BYTES)
    script = fwsim.script_bytes(b"")
    img[:len(script)] = script
    if reservation is not None:
        img[AUTH_BASE + 36:AUTH_BASE + 44] = struct.pack("<II", reservation, ~reservation & 0xFFFFFFFF)
    return bytes(img)


def run(tmp_path, time_us, timed, reservation):
    (tmp_path / "u0.bin").write_bytes(fwsim.timed_chunks(timed))
    args = ["--uart0-out", str(tmp_path / "u0out.bin"), "--uart0-timed", str(tmp_path / "u0.bin")]
    sim = fwsim.run_harness(tmp_path, time_us, eeprom=eeprom_image(reservation), extra=args, elf=ELF)
    frames = FrameReader().feed((tmp_path / "u0out.bin").read_bytes())
    return sim, [(f.body["type"], f.seq, f.body["result"]) for f in frames if f.type == Cmd.ACK]


def test_key_over_host_link_then_authenticated_edges_equal_python(tmp_path):
    four = [IDX[n] for n in ("LANDING", "ARMED", "HOVERING", "LANDING")]
    cmds = [encode_frame(Cmd.SEND_VALUE1, 2, sensor=2, axis=1, value=0.258),
            encode_frame(Cmd.SEND_PREDEFINED, 3, mode=2, count=4, symbols=four),
            encode_frame(Cmd.SEND_SYMBOLS, 4, led_mask=0b0101, count=2, symbols=[IDX["O"], IDX["K"]])]
    txs = [messages.mode1_value(CB, 2, 1, 0.258),
           messages.offline(CB, [CB.symbols[i].text for i in four], 2),
           Transmission(tuple(("O", "K") if k in (0, 2) else () for k in range(P)))]
    signed, nxt = auth.sign_transmissions(CB, txs, KEY, 5000)
    assert nxt == 5000 + 1 + 3 + 1  # mode 1: one counter; LANDING twice in mode 2: one; OK on 2 LEDs: one
    tl = build_timeline(CB, signed)
    sim, acks = run(tmp_path, tl.end_us + 400_000,
                    [(5_000, encode_frame(Cmd.SET_AUTH_KEY, 1, key=KEY)), (300_000, b"".join(cmds))], 5000)
    # SET_AUTH_KEY writes 36 EEPROM bytes (~3.4 ms each) before its ACK: the host waits for the ACK
    assert acks == [(int(Cmd.SET_AUTH_KEY), 1, 0), (3, 2, 0), (2, 3, 0), (7, 4, 0)]
    worst = fwsim.compare_edges(sim.per_led, list(tl.edges), TOL_US)
    assert worst <= 2.0, worst
    edges = [fwsim.np.rint(e).astype(fwsim.np.int64) for e in sim.per_led]
    good = decode_edges(CB, edges, auth=auth.Verifier(KEY))
    assert len(good.messages) == 4 + 4 + 2 and all(m.status == "ok" for m in good.messages), \
        [(m.status, m.reason) for m in good.messages]
    assert sorted({m.counter for m in good.messages}) == [5000, 5001, 5002, 5003, 5004]
    for key in (bytes(32), None):
        bad = decode_edges(CB, edges, auth=auth.Verifier(key))
        assert {m.status for m in bad.messages} == {"unauthenticated"}


def test_unkeyed_firmware_is_unauthenticated_and_starts_at_0(tmp_path):
    cmd = encode_frame(Cmd.SEND_PREDEFINED, 7, mode=1, count=1, symbols=[IDX["EMERGENCY_LANDING"]])
    signed, _ = auth.sign_transmissions(CB, [messages.offline(CB, ["Emergency landing"], 1)], bytes(32), 0)
    tl = build_timeline(CB, signed)
    sim, acks = run(tmp_path, tl.end_us + 60_000, [(5_000, cmd)], None)
    assert acks == [(2, 7, int(Result.OK))]
    fwsim.compare_edges(sim.per_led, list(tl.edges), TOL_US)
    edges = [fwsim.np.rint(e).astype(fwsim.np.int64) for e in sim.per_led]
    r = decode_edges(CB, edges, auth=auth.Verifier(KEY))
    assert r.messages and {m.status for m in r.messages} == {"unauthenticated"}
