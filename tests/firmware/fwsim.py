"""Helpers for the firmware tests: build with make, the EEPROM message script, the simavr harness.

The EEPROM script format is the firmware's own (firmware/arduino/npulse_tx/src/script.h).
"""

from __future__ import annotations

import struct
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from npulse.host.fwemu import (ELF, F_CPU, HARNESS, build_lock, REC_ALL, REC_MODE3, REC_ONLINE, REC_PER_LED,  # noqa: F401
                                REC_PERIOD, REC_REDUNDANCY, REC_SCHEME, REC_VALUE1, REC_VALUE2, harness_edges,
                                script_bytes, toolchain_missing)

ROOT = Path(__file__).resolve().parents[2]


NATIVE_RUNNER = "build/firmware-native/run_tests"  # what `make firmware-test-native` builds, then runs


def make(*targets: str) -> subprocess.CompletedProcess:
    with build_lock(*targets):
        r = subprocess.run(["make", "-s", "-j8", *targets], cwd=ROOT, capture_output=True, text=True)
    if r.returncode != 0:
        raise AssertionError(f"make {' '.join(targets)} failed:\n{r.stdout}\n{r.stderr}")
    return r


def rec_per_led(per_led_indices: list[list[int]]) -> bytes:
    out = bytes([REC_PER_LED])
    for syms in per_led_indices:
        out += bytes([len(syms), *syms])
    return out


def rec_all(indices: list[int]) -> bytes:
    return bytes([REC_ALL, len(indices), *indices])


def rec_scheme(scheme: str) -> bytes:
    return bytes([REC_SCHEME, 1 if scheme == "fixed" else 0])


@dataclass
class SimEdges:
    per_led: list[np.ndarray]  # edge times in µs (float, from exact cycles)
    csv_path: Path
    stderr: str


def run_harness(tmp: Path, time_us: int, eeprom: bytes | None = None, leds: int = 4,
                extra: list[str] | None = None, elf: Path = ELF) -> SimEdges:
    eeprom_path = None
    if eeprom is not None:
        eeprom_path = tmp / "eeprom.bin"
        eeprom_path.write_bytes(eeprom)
    per, stderr = harness_edges(time_us, tmp / "edges.csv", eeprom_path, extra or [], elf, leds, timeout_s=120)
    return SimEdges(per, tmp / "edges.csv", stderr)


def compare_edges(sim: list[np.ndarray], want: list[np.ndarray], tol_us: float = 10.0) -> float:
    """Align on the first edge (the firmware's time 0 is its boot time) and require every edge of every
    LED within tol_us of the Python timeline. Returns the largest deviation."""
    firsts = [(w[0], s[0]) for w, s in zip(want, sim) if len(w) and len(s)]
    assert firsts, "no edges at all"
    w0 = min(f[0] for f in firsts)
    s0 = min(f[1] for f in firsts)
    worst = 0.0
    for led, (s, w) in enumerate(zip(sim, want)):
        assert len(s) == len(w), f"LED {led}: {len(s)} edges from the firmware, {len(w)} in the timeline"
        if not len(w):
            continue
        dev = np.abs((s - s0) - (w - w0))
        i = int(np.argmax(dev))
        assert dev[i] <= tol_us, (
            f"LED {led} edge {i}: firmware {s[i] - s0:.2f} µs, timeline {w[i] - w0} µs "
            f"(deviation {dev[i]:.2f} µs > {tol_us} µs)")
        worst = max(worst, float(dev[i]))
    return worst


def decode(cb, sim: SimEdges):
    """The protocol's reference decoder on the emulated LED edges (rounded to integer µs)."""
    from npulse.protocol.decoder import decode_edges

    return decode_edges(cb, [np.rint(e).astype(np.int64) for e in sim.per_led])


def group_messages(messages):
    """Decoded messages grouped by transmission (same start within 1 ms), in time order."""
    groups: list[list] = []
    for m in sorted(messages, key=lambda m: (m.start_us, m.leds)):
        if groups and abs(m.start_us - groups[-1][0].start_us) < 1000:
            groups[-1].append(m)
        else:
            groups.append([m])
    return groups


def timed_chunks(chunks: list[tuple[int, bytes]]) -> bytes:
    """The harness's --uartN-timed format: (t_us, bytes) chunks released at their times."""
    return b"".join(struct.pack("<QI", t, len(b)) + b for t, b in chunks)


def rec_online(mode: int, period_ms: int, sources: int) -> bytes:
    """Online scheme record; sources: 1 local IMU, 2 flight controller, 4 flight controller IMU."""
    return bytes([REC_ONLINE, mode]) + struct.pack("<I", period_ms) + bytes([sources])
