"""One float5 rounding rule on both sides (SPEC.md, Float5): the firmware's float5_encode, built
natively (`make float5-cli`), and Python's float5.encode give the same digits and the same
saturation flag for every float32 value tried: every exact binary tie d.dd5 x 10^e in range and
its float32 neighbours, the decade and range boundaries, and random bit patterns (seeded).
NaN and +/-inf: Python raises, the firmware says FLOAT5_INVALID."""

from __future__ import annotations

import math
import shutil
import subprocess
from fractions import Fraction

import numpy as np
import pytest

import fwsim
from fwsim import ROOT

from npulse.protocol import float5
from npulse.protocol.errors import Float5RangeError

SEED = 20240515
CLI = ROOT / "build" / "firmware-native" / "float5_cli"
OK, SATURATED, INVALID = 0, 1, 2

pytestmark = pytest.mark.skipif(shutil.which("g++") is None, reason="g++ not found")


def _f32(x: float) -> np.float32:
    return np.float32(x)


def _neighbours(bits: np.ndarray, k: int) -> np.ndarray:
    """bits and the k float32 patterns on either side (same sign; 32-bit wrap is harmless)."""
    offs = np.arange(-k, k + 1, dtype=np.int64)
    return ((bits.astype(np.int64)[:, None] + offs[None, :]) & 0xFFFFFFFF).astype(np.uint32).ravel()


def tie_values() -> tuple[np.ndarray, int]:
    """Every (N + 1/2) x 10^q (N = 99..999, exponents of the range) that float32 holds exactly,
    and the float32 next to every such decimal tie whether exact or not. Returns (bits, exact ties)."""
    exact = []
    near = []
    for e in range(-11, 12):
        for n in range(99, 1001):
            t = Fraction(2 * n + 1, 2) * Fraction(10) ** (e - 2)
            f = _f32(float(t))
            if not np.isfinite(f) or f == 0:
                continue
            near.append(f)
            if Fraction(float(f)) == t:
                exact.append(f)
    ex = np.array(exact, dtype=np.float32).view(np.uint32)
    nr = np.array(near, dtype=np.float32).view(np.uint32)
    return np.concatenate([_neighbours(ex, 3), _neighbours(nr, 2)]), len(exact)


def boundary_values() -> np.ndarray:
    """Decades 10^e, the carries 9.995 x 10^e, the range ends, zero, extremes: +-8 ulp."""
    xs = [0.0, 1e-9, 9.99e9, 9.995e9, 9.995e-10, 1e10, 2.0 ** -30, 2.0 ** 34]
    for e in range(-12, 12):
        xs += [10.0 ** e, 9.995 * 10.0 ** e, 9.9949999 * 10.0 ** e, 1.0005 * 10.0 ** e]
    bits = np.array(xs, dtype=np.float32).view(np.uint32)
    special = np.array([0, 1, 0x7F7FFFFF, 0x7F800000, 0x7FC00000, 0x00800000, 0x007FFFFF], dtype=np.uint32)
    return np.concatenate([_neighbours(bits, 8), special])


def random_values(rng: np.random.Generator) -> np.ndarray:
    """Random bit patterns (any exponent, NaN/inf included) and random values within the range."""
    anybits = rng.integers(0, 2 ** 32, size=60_000, dtype=np.uint64).astype(np.uint32)
    inrange = (10.0 ** rng.uniform(-9.5, 10.5, size=120_000)).astype(np.float32).view(np.uint32)
    # 3-significant-digit decimals and their neighbours (the values a sensor typically gives)
    dec = (rng.integers(100, 1000, size=20_000) * 10.0 ** rng.integers(-11, 8, size=20_000))
    decbits = _neighbours(dec.astype(np.float32).view(np.uint32), 1)
    return np.concatenate([anybits, inrange, decbits])


def python_encode(bits: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(digits as int SDDDE, status) from npulse.protocol.float5 for each float32 pattern."""
    with np.errstate(invalid="ignore"):  # NaN patterns
        vals = bits.view(np.float32).astype(np.float64)
    digits = np.empty(len(bits), dtype=np.int64)
    status = np.empty(len(bits), dtype=np.int64)
    for i, x in enumerate(vals.tolist()):
        try:
            f = float5.encode(x, saturate=True)
        except Float5RangeError:
            digits[i], status[i] = 10000, INVALID
            continue
        d = f.digits
        digits[i] = (((d[0] * 10 + d[1]) * 10 + d[2]) * 10 + d[3]) * 10 + d[4]
        status[i] = SATURATED if f.saturated else OK
    return digits, status


def firmware_encode(bits: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r = subprocess.run([str(CLI)], input=bits.astype("<u4").tobytes(), capture_output=True, timeout=300)
    assert r.returncode == 0, r.stderr.decode(errors="replace")
    out = np.frombuffer(r.stdout, dtype=np.uint8).reshape(-1, 6).astype(np.int64)
    assert len(out) == len(bits)
    d = out[:, :5]
    digits = (((d[:, 0] * 10 + d[:, 1]) * 10 + d[:, 2]) * 10 + d[:, 3]) * 10 + d[:, 4]
    return digits, out[:, 5]


@pytest.fixture(scope="module")
def cli():
    fwsim.make("float5-cli")
    return CLI


def test_firmware_float5_equals_python(cli):
    rng = np.random.default_rng(SEED)
    ties, n_exact = tie_values()
    bits = np.concatenate([ties, boundary_values(), random_values(rng)])
    bits = np.concatenate([bits, bits ^ np.uint32(0x80000000)])  # both signs
    print(f"seed {SEED}: {len(bits)} float32 values, {n_exact} exact decimal ties (x2 signs)")
    assert len(bits) >= 200_000 and n_exact >= 1000, (len(bits), n_exact)
    py_d, py_s = python_encode(bits)
    fw_d, fw_s = firmware_encode(bits)
    diff = np.flatnonzero((py_d != fw_d) | (py_s != fw_s))
    vals = bits.view(np.float32)
    show = [f"{float(vals[i])!r} (0x{int(bits[i]):08x}): python {py_d[i]}/{py_s[i]} firmware {fw_d[i]}/{fw_s[i]}"
            for i in diff[:10]]
    assert len(diff) == 0, f"seed {SEED}: {len(diff)} of {len(bits)} differ:\n" + "\n".join(show)
    finite = np.isfinite(vals)
    assert (fw_s[~finite] == INVALID).all()
    assert (fw_s[finite] != INVALID).all()


@pytest.mark.parametrize("x,code", [
    (1.125, "11120"),         # exact tie: to even (not 11130)
    (45.05, "14501"),         # float32 45.05 = 45.04999923...: 4.50e1, not 4.51e1
    (1.0049999952316284, "11000"),
    (0.5625, "45621"),        # 5.625e-1, exact tie: 5.62
    (0.0625, "46252"),        # 6.25e-2 exact: stays 6.25
    (2.5, "12500"),
])
def test_known_ties_and_near_ties(cli, x, code):
    f = _f32(x)
    exact = Fraction(float(f))
    want = str(float5.encode(float(f)))
    # the rule itself, on the exact value: round to 3 significant digits, ties to even
    e = math.floor(math.log10(exact))
    q = exact / Fraction(10) ** (e - 2)
    n = round(q)  # Fraction.__round__ is half-to-even
    if n == 1000:
        n, e = 100, e + 1
    assert want[1:4] == f"{n:03d}" and int(want[4]) == abs(e), (x, want, n, e)
    fw_d, fw_s = firmware_encode(np.array([f], dtype=np.float32).view(np.uint32))
    assert str(int(fw_d[0])) == want == code and fw_s[0] == OK
