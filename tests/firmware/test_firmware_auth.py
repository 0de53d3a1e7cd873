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

import hashlib
import shutil
import struct

import numpy as np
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
KEY2 = bytes.fromhex("0badcafe" * 8)
EEPROM_BYTES = 4096
AUTH_BASE = EEPROM_BYTES - 64  # src/auth.h kAuthEepromBytes at the end of the EEPROM
TOL_US = 10.0


def build_auth_firmware() -> None:
    src = ROOT / "firmware" / "arduino" / "npulse_tx"
    if SKETCH.exists():
        shutil.rmtree(SKETCH)
    shutil.copytree(src, SKETCH)
    gen = SKETCH / "src" / "generated"
    cache = ROOT / "build" / "auth-generated"  # the tables as last written: unchanged ones keep their mtime,
    cache.mkdir(parents=True, exist_ok=True)   # so make rebuilds only what changed
    for name, text in ((codegen.CPP_HEADER, codegen.cpp_header(CB, YAML)), (codegen.CPP_SOURCE, codegen.cpp_source(CB, YAML))):
        if not (cache / name).exists() or (cache / name).read_text() != text:
            (cache / name).write_text(text)
        shutil.copy2(cache / name, gen / name)
    fwsim.make("firmware", "simavr-harness", f"FW_SKETCH={SKETCH.relative_to(ROOT)}", "FW_BUILD=build/firmware-auth")


@pytest.fixture(scope="module", autouse=True)
def built():
    build_auth_firmware()


def eeprom_image(reservation: int | None, key: bytes | None = None) -> bytes:
    """The empty script (the firmware blinks only what the host sends), erased EEPROM up to the auth
    area, and there (src/auth.h) the key with its check (the first 4 bytes of SHA-256(key); None:
    erased, no key) and slot A = ``reservation`` (None: erased, the counter starts at 0)."""
    img = bytearray(b"\xff" * EEPROM_BYTES)
    script = fwsim.script_bytes(b"")
    img[:len(script)] = script
    if key is not None:
        img[AUTH_BASE:AUTH_BASE + 36] = key + hashlib.sha256(key).digest()[:4]
    if reservation is not None:
        img[AUTH_BASE + 36:AUTH_BASE + 44] = struct.pack("<II", reservation, ~reservation & 0xFFFFFFFF)
    return bytes(img)


def run(tmp_path, time_us, timed, reservation, key=None):
    (tmp_path / "u0.bin").write_bytes(fwsim.timed_chunks(timed))
    args = ["--uart0-out", str(tmp_path / "u0out.bin"), "--uart0-timed", str(tmp_path / "u0.bin")]
    sim = fwsim.run_harness(tmp_path, time_us, eeprom=eeprom_image(reservation, key), extra=args, elf=ELF)
    frames = FrameReader().feed((tmp_path / "u0out.bin").read_bytes())
    return sim, [(f.body["type"], f.seq, f.body["result"]) for f in frames if f.type == Cmd.ACK]


def test_key_over_host_link_then_authenticated_edges_equal_python(tmp_path):
    """EEPROM: KEY stored, counter reservation 5000 (a reboot after 5000 messages). SET_AUTH_KEY with
    the same key keeps the counter; then the sends; then another key restarts it at 0."""
    four = [IDX[n] for n in ("LANDING", "ARMED", "HOVERING", "LANDING")]
    cmds = [encode_frame(Cmd.SEND_VALUE1, 2, sensor=2, axis=1, value=0.258),
            encode_frame(Cmd.SEND_PREDEFINED, 3, mode=2, count=4, symbols=four)]
    txs = [messages.mode1_value(CB, 2, 1, 0.258), messages.offline(CB, [CB.symbols[i].text for i in four], 2)]
    signed, nxt = auth.sign_transmissions(CB, txs, KEY, 5000)
    assert nxt == 5000 + 1 + 3  # mode 1: one counter for all LEDs; LANDING twice in mode 2: one
    later = [messages.offline(CB, ["Armed"], 1)]
    signed2, _ = auth.sign_transmissions(CB, later, KEY2, 0)
    tl = build_timeline(CB, signed + signed2)
    t_new = 300_000 + tl.transmission_starts[1] + 100_000  # KEY2 arrives while the 2nd transmission blinks
    sim, acks = run(tmp_path, tl.end_us + 400_000,
                    [(5_000, encode_frame(Cmd.SET_AUTH_KEY, 1, key=KEY)), (300_000, b"".join(cmds)),
                     (t_new, encode_frame(Cmd.SET_AUTH_KEY, 4, key=KEY2) +
                      encode_frame(Cmd.SEND_PREDEFINED, 5, mode=1, count=1, symbols=[IDX["ARMED"]]))],
                    5000, KEY)
    # SET_AUTH_KEY writes up to 52 EEPROM bytes (~3.4 ms each) before its ACK: a host waits for it
    assert acks == [(int(Cmd.SET_AUTH_KEY), 1, 0), (3, 2, 0), (2, 3, 0), (int(Cmd.SET_AUTH_KEY), 4, 0), (2, 5, 0)]
    worst = fwsim.compare_edges(sim.per_led, list(tl.edges), TOL_US)
    assert worst <= 2.0, worst
    edges = [np.rint(e).astype(np.int64) for e in sim.per_led]
    split = min(int(e[0]) for e in edges if len(e)) + tl.transmission_starts[2] - CB.link.G_T // 2
    first = [e[e < split] for e in edges]
    second = [e[e >= split] for e in edges]
    good = decode_edges(CB, first, auth=auth.Verifier(KEY))
    assert len(good.messages) == 4 + 4 and all(m.status == "ok" for m in good.messages), \
        [(m.status, m.reason) for m in good.messages]
    assert sorted({m.counter for m in good.messages}) == [5000, 5001, 5002, 5003]
    for key in (bytes(32), KEY2, None):
        bad = decode_edges(CB, first, auth=auth.Verifier(key))
        assert {m.status for m in bad.messages} == {"unauthenticated"}
    new = decode_edges(CB, second, auth=auth.Verifier(KEY2))
    assert [(m.status, m.counter) for m in new.messages] == [("ok", 0)] * P
    assert {m.status for m in decode_edges(CB, second, auth=auth.Verifier(KEY)).messages} == {"unauthenticated"}


def test_unkeyed_firmware_is_unauthenticated_and_starts_at_0(tmp_path):
    cmd = encode_frame(Cmd.SEND_PREDEFINED, 7, mode=1, count=1, symbols=[IDX["EMERGENCY_LANDING"]])
    signed, _ = auth.sign_transmissions(CB, [messages.offline(CB, ["Emergency landing"], 1)], bytes(32), 0)
    tl = build_timeline(CB, signed)
    sim, acks = run(tmp_path, tl.end_us + 60_000, [(5_000, cmd)], None)
    assert acks == [(2, 7, int(Result.OK))]
    fwsim.compare_edges(sim.per_led, list(tl.edges), TOL_US)
    edges = [np.rint(e).astype(np.int64) for e in sim.per_led]
    r = decode_edges(CB, edges, auth=auth.Verifier(KEY))
    assert r.messages and {m.status for m in r.messages} == {"unauthenticated"}
