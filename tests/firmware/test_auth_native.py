"""The firmware's authentication (issue 13 item 4), built natively with the tables of
codebooks/paper-90-auth.yaml: src/sha256.cpp equals hashlib (FIPS 180-4 examples, every padding
boundary) and its HMAC the RFC 4231 vectors and Python's hmac on random keys and messages
(hypothesis); src/auth.cpp signs a transmission exactly as protocol/auth.py does (same counter and
tag symbols, LED edges equal the Python timeline edge-exact); the counter reservation in EEPROM
never gives a counter twice across reboots.

The shipped firmware is built with paper-90 (no link.auth: the code compiles away); this test builds
the same sources against generated tables of the authenticated codebook.
"""

from __future__ import annotations

import hashlib
import hmac
import random
import shutil
import subprocess

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from npulse.protocol import auth, codegen, timeline
from npulse.protocol.codebook import load_codebook
from npulse.protocol.messages import Transmission

from fwsim import ROOT

SRC = ROOT / "firmware" / "arduino" / "npulse_tx" / "src"
YAML = "codebooks/paper-90-auth.yaml"
CB = load_codebook(ROOT / YAML)
P = CB.link.leds

pytestmark = pytest.mark.skipif(shutil.which("g++") is None, reason="g++ not found: native build needs it")

# RFC 4231 Sect. 4.2-4.8: (key, data, HMAC-SHA-256; test case 5 is truncated to 128 bits)
RFC4231 = [
    (b"\x0b" * 20, b"Hi There", "b0344c61d8db38535ca8afceaf0bf12b881dc200c9833da726e9376c2e32cff7"),
    (b"Jefe", b"what do ya want for nothing?", "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843"),
    (b"\xaa" * 20, b"\xdd" * 50, "773ea91e36800e46854db8ebd09181a72959098b3ef8c122d9635514ced565fe"),
    (bytes(range(1, 26)), b"\xcd" * 50, "82558a389a443c0ea4cc819899f2083a85f0faa3e578f8077a2e3ff46729665b"),
    (b"\x0c" * 20, b"Test With Truncation", "a3b6167473100ee06e0c796c2955552b"),
    (b"\xaa" * 131, b"Test Using Larger Than Block-Size Key - Hash Key First",
     "60e431591ee0b67f0d8a26aacbf5b77f8e0bc6213728c5140546040f0ee37f54"),
    (b"\xaa" * 131, b"This is a test using a larger than block-size key and a larger than block-size data. "
     b"The key needs to be hashed before being used by the HMAC algorithm.",
     "9b09ffa71b942fcb27635fbcd5b0e944bfdc63644f0713938a7f51535c3a35e2"),
]


@pytest.fixture(scope="module")
def driver(tmp_path_factory):
    d = tmp_path_factory.mktemp("auth_fw")
    (d / "generated").mkdir()
    for f in ("timeline.h", "timeline.cpp", "sha256.h", "sha256.cpp", "auth.h", "auth.cpp"):
        shutil.copy(SRC / f, d / f)
    (d / "generated" / codegen.CPP_HEADER).write_text(codegen.cpp_header(CB, YAML))
    (d / "generated" / codegen.CPP_SOURCE).write_text(codegen.cpp_source(CB, YAML))
    exe = d / "auth_driver"
    r = subprocess.run(["g++", "-std=c++11", "-O1", "-Wall", "-Wextra", "-Werror", "-fsanitize=address,undefined",
                        "-fno-sanitize-recover=all", f"-I{d}", str(d / "timeline.cpp"), str(d / "sha256.cpp"),
                        str(d / "auth.cpp"), str(d / "generated" / codegen.CPP_SOURCE),
                        str(ROOT / "tests" / "firmware" / "tools" / "auth_driver.cpp"), "-o", str(exe)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return exe


def run(exe, lines: list[str]) -> list[str]:
    r = subprocess.run([str(exe)], input="\n".join(lines) + "\n", capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    out = r.stdout.splitlines()
    assert len(out) == len(lines)
    return out


def hx(b: bytes) -> str:
    return b.hex() or "-"


def test_sha256_fips_examples_and_padding_boundaries(driver):
    msgs = [b"abc", b"", b"abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"]
    msgs += [bytes(range(n % 256)) * 1 + b"x" * n for n in (54, 55, 56, 63, 64, 65, 119, 120, 128)]
    got = run(driver, [f"D {hx(m)}" for m in msgs])
    assert got[0] == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"  # FIPS 180-4 B.1
    assert got == [hashlib.sha256(m).hexdigest() for m in msgs]


def test_hmac_rfc4231_vectors(driver):
    got = run(driver, [f"H {hx(k)} {hx(m)}" for k, m, _ in RFC4231])
    for (k, m, want), g in zip(RFC4231, got):
        assert hmac.new(k, m, hashlib.sha256).hexdigest().startswith(want)  # the vectors themselves
        assert g.startswith(want)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(st.binary(min_size=0, max_size=100), st.binary(min_size=0, max_size=200)),
                min_size=1, max_size=10))
def test_hmac_equals_python_for_random_messages(driver, cases):
    got = run(driver, [f"H {hx(k)} {hx(m)}" for k, m in cases])
    assert got == [hmac.new(k, m, hashlib.sha256).hexdigest() for k, m in cases]


def _python(key, counter0, per_led, scheme):
    tr = Transmission(tuple(tuple(CB.symbols[i].name for i in m) for m in per_led))
    (signed,), nxt = auth.sign_transmissions(CB, [tr], key, counter0)
    tl = timeline.build_timeline(CB, [Transmission(signed.per_led, start_us=0)], scheme)
    return [[CB.index_of[n] for n in m] for m in signed.per_led], [e.tolist() for e in tl.edges]


_letters = [i for i, s in enumerate(CB.symbols) if s.kind == "letter"]
_digits = [i for i, s in enumerate(CB.symbols) if s.kind == "digit"]
_single = [i for i, s in enumerate(CB.symbols) if s.kind in ("message", "led_id")]
_msg = st.one_of(st.lists(st.sampled_from(_letters), min_size=1, max_size=11),
                 st.lists(st.sampled_from(_digits), min_size=1, max_size=7),
                 st.sampled_from(_single).map(lambda i: [i]), st.just([]))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.binary(min_size=32, max_size=32), st.integers(0, 2 ** 24 - 8), st.sampled_from(["dynamic", "fixed"]),
       st.one_of(_msg.map(lambda m: [m] * P), st.lists(_msg, min_size=P, max_size=P)))
def test_firmware_signs_like_python(driver, key, counter0, scheme, per_led):
    line = f"S {key.hex()} {counter0} {1 if scheme == 'fixed' else 0} " + " ".join(
        f"{len(m)} " + " ".join(map(str, m)) for m in per_led)
    (out,) = run(driver, [line])
    syms_part, edges_part = out.split("|")
    fw_syms = [list(map(int, s.split()))[1:] for s in syms_part.split(";")]
    fw_edges = [list(map(int, s.split())) for s in edges_part.split(";")]
    py_syms, py_edges = _python(key, counter0, per_led, scheme)
    assert fw_syms == py_syms
    assert fw_edges == py_edges


def test_firmware_truncates_to_the_room_left():
    assert auth.max_data_symbols(CB) == 11  # q - 2 = 27, less 16 auth symbols


def test_counter_never_repeats_across_reboots(driver):
    (out,) = run(driver, ["P 2500 3"])
    boots = [tuple(map(int, b.split())) for b in out.split(";")]
    block = 1024
    # boot 1 starts at 0; each boot starts at the reservation the previous one wrote, above all it sent
    assert boots[0][0] == 0
    for (f0, l0, w0, r0), (f1, l1, w1, r1) in zip(boots, boots[1:]):
        assert f1 > l0 and f1 == r0
    for first, last, writes, reserved in boots:
        assert last == first + 2500 - 1
        assert writes == -(-2500 // block)  # one slot write per 1024 messages (EEPROM wear)
        assert first <= last < reserved <= first + writes * block


def test_unkeyed_signs_with_the_zero_key(driver):
    # the driver sets the key; an all-zero key gives the tags Python computes with bytes(32)
    per = [[_letters[0]]] * P
    (out,) = run(driver, [f"S {bytes(32).hex()} 5 0 " + " ".join("1 " + str(m[0]) for m in per)])
    assert [list(map(int, s.split()))[1:] for s in out.split("|")[0].split(";")] == _python(bytes(32), 5, per, "dynamic")[0]


def test_random_seeded_batch(driver):
    """A seeded batch (seed 1304) of mode-2 style transmissions, every LED its own message."""
    rnd = random.Random(1304)
    lines, want = [], []
    for _ in range(20):
        key = bytes(rnd.randrange(256) for _ in range(32))
        c0 = rnd.randrange(2 ** 20)
        per = [[rnd.choice(_digits) for _ in range(rnd.randint(1, 6))] for _ in range(P)]
        lines.append(f"S {key.hex()} {c0} 0 " + " ".join(f"{len(m)} " + " ".join(map(str, m)) for m in per))
        want.append(_python(key, c0, per, "dynamic"))
    for out, (syms, edges) in zip(run(driver, lines), want):
        s, e = out.split("|")
        assert [list(map(int, x.split()))[1:] for x in s.split(";")] == syms
        assert [list(map(int, x.split())) for x in e.split(";")] == edges


def test_new_key_restarts_the_counter_same_key_keeps_it(driver):
    (out,) = run(driver, ["K"])
    counters, reboot = out.split(" | ")
    assert list(map(int, counters.split())) == [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 0, 1, 2, 3, 4]
    keyed, counter = map(int, reboot.split())
    assert keyed == 1 and counter == 1024  # key B kept; the counter resumes at its reservation
