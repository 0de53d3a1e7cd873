"""The transmitter firmware in the emulator (simavr), for the demo: build it, give it a message
script in EEPROM, run it, and read back its LED edges.

The script layout is the firmware's own (firmware/README.md, "Schemes"): ``'N' 'P' 0x01 flags len
records crc16``; records used here: 07 min-period (µs, u32), 05 sensor axis f32 (a mode-1 value),
02 n symbols (the same symbols on all LEDs). Emulated time 0 is the firmware's boot.
"""

from __future__ import annotations

import binascii
import contextlib
import csv
import fcntl
import shutil
import struct
import subprocess
from pathlib import Path

import numpy as np

from npulse.protocol.codebook import Codebook
from npulse.protocol.errors import NpulseError

ROOT = Path(__file__).resolve().parent.parent
ELF = ROOT / "build" / "firmware" / "npulse_tx.elf"
HARNESS = ROOT / "build" / "sim" / "npulse_harness"
F_CPU = 16_000_000
# the script's record codes (firmware/arduino/npulse_tx/src/script.h)
(REC_SCHEME, REC_ALL, REC_PER_LED, REC_MODE3, REC_VALUE1, REC_VALUE2, REC_PERIOD, REC_REDUNDANCY,
 REC_ONLINE) = range(1, 10)


class FirmwareEmulatorError(NpulseError):
    pass


# the folders each make goal writes (firmware/firmware.mk); FW_BUILD=... moves the firmware's
_GOAL_DIRS = {"firmware": None, "simavr-harness": "build/sim", "firmware-test-native": "build/firmware-native",
              "float5-cli": "build/firmware-native", "firmware-mavlink-replay": "build/firmware-native",
              "build/firmware-native/run_tests": "build/firmware-native"}


@contextlib.contextmanager
def build_lock(*targets: str):
    """Hold an exclusive lock (``build/.lock-<folder>``, fcntl.flock) on each folder that ``make
    *targets`` writes, so that test processes running at the same time (pytest-xdist workers, or a
    second pytest) never build into the same folder at once; the second one then finds it up to date.
    Locks are taken in sorted order (no deadlock); a goal not in _GOAL_DIRS locks its own name."""
    fw_build = next((t.split("=", 1)[1] for t in targets if t.startswith("FW_BUILD=")), "build/firmware")
    names = sorted({fw_build if g == "firmware" else _GOAL_DIRS.get(g, g) for g in targets if "=" not in g})
    lock_dir = ROOT / "build"
    lock_dir.mkdir(exist_ok=True)
    with contextlib.ExitStack() as stack:
        for name in names:
            fh = stack.enter_context(open(lock_dir / f".lock-{name.replace('/', '_')}", "w"))
            fcntl.flock(fh, fcntl.LOCK_EX)  # released when the file closes
        yield


def toolchain_missing() -> str | None:
    """Why the firmware cannot be built and emulated here (None: it can)."""
    if not (ROOT / "Makefile").is_file() or not (ROOT / "firmware" / "firmware.mk").is_file():
        return "the firmware sources are not here (an installed npulse; run from a checkout)"
    for tool in ("make", "avr-gcc", "avr-g++", "avr-size", "cc", "pkg-config"):
        if shutil.which(tool) is None:
            return f"{tool} not found (run tools/install_avr_toolchain.sh)"
    if subprocess.run(["pkg-config", "--exists", "simavr"], capture_output=True).returncode != 0:
        return "libsimavr-dev not installed (run tools/install_avr_toolchain.sh)"
    if not Path("/usr/share/arduino/hardware/arduino/avr/cores/arduino").is_dir():
        return "arduino-core-avr not installed (run tools/install_avr_toolchain.sh)"
    return None


def script_bytes(records: bytes, repeat: bool = False) -> bytes:
    """A whole EEPROM script: header, records, CRC-16/CCITT-FALSE over everything before it."""
    if len(records) > 255:
        raise FirmwareEmulatorError("script records longer than the firmware's 255-byte limit")
    body = b"NP\x01" + bytes([1 if repeat else 0, len(records)]) + records
    return body + struct.pack("<H", binascii.crc_hqx(body, 0xFFFF))


def build() -> None:
    """make the firmware ELF and the simavr harness, holding build_lock as the tests do."""
    with build_lock("firmware", "simavr-harness"):
        r = subprocess.run(["make", "-s", "firmware", "simavr-harness"], cwd=ROOT, capture_output=True, text=True)
    if r.returncode != 0:
        raise FirmwareEmulatorError(f"make firmware simavr-harness failed:\n{r.stderr[-2000:]}")


def script(cb: Codebook, transmissions: list[dict], period_us: int) -> bytes:
    """EEPROM bytes: one record per bridge transmission (sent.json), one per period."""
    rec = bytes([REC_PERIOD]) + struct.pack("<I", period_us)
    for tr in transmissions:
        if tr["kind"] == "value1":
            v = tr["values"][0]
            rec += bytes([REC_VALUE1, cb.sensor(v["sensor"]).code, cb.axis_code(v["axis"])]) + struct.pack("<f", v["sent"])
        else:
            syms = [cb.index_of[n] for n in tr["per_led"][0]]
            rec += bytes([REC_ALL, len(syms), *syms])
    return script_bytes(rec)


def harness_edges(time_us: int, csv_path: Path, eeprom_path: Path | None = None, extra: list[str] | tuple = (),
                  elf: Path = ELF, leds: int = 4, timeout_s: float = 600) -> tuple[list[np.ndarray], str]:
    """Run ``elf`` in the simavr harness for ``time_us`` of emulated time, the LED edges written to
    ``csv_path``; returns each LED's edge times (``read_harness_edges``) and the harness's stderr."""
    args = [str(HARNESS), str(elf), "--time-us", str(time_us), "--csv", str(csv_path), "--cycles"]
    if eeprom_path is not None:
        args += ["--eeprom", str(eeprom_path)]
    args += list(extra)
    r = subprocess.run(args, capture_output=True, text=True, timeout=timeout_s)
    if r.returncode != 0:
        raise FirmwareEmulatorError(f"simavr harness failed ({r.returncode}):\n{r.stderr[-2000:]}")
    return read_harness_edges(csv_path, leds), r.stderr


def read_harness_edges(csv_path: Path, leds: int = 4) -> list[np.ndarray]:
    """Each LED's edge times in µs since boot (cycle / 16, float) from the harness's CSV
    (``led,t_us,level,cycle``); the edges of each LED must alternate (on, off, ...) from off."""
    per: list[list[float]] = [[] for _ in range(leds)]
    last_level = [0] * leds
    with open(csv_path, newline="") as fh:
        rd = csv.DictReader(fh)
        if rd.fieldnames != ["led", "t_us", "level", "cycle"]:
            raise FirmwareEmulatorError(f"{csv_path}:1: unexpected header {rd.fieldnames}")
        for row in rd:
            led, level = int(row["led"]), int(row["level"])
            if level == last_level[led]:
                raise FirmwareEmulatorError(f"{csv_path}:{rd.line_num}: LED {led} edges do not alternate "
                                            f"(cycle {row['cycle']})")
            last_level[led] = level
            per[led].append(int(row["cycle"]) / (F_CPU / 1e6))
    return [np.array(p, dtype=np.float64) for p in per]


def run(eeprom: bytes, time_us: int, workdir: Path, leds: int = 4) -> list[np.ndarray]:
    """LED edge times (integer µs since boot) recorded from the emulated ATmega2560."""
    (workdir / "eeprom.bin").write_bytes(eeprom)
    per, _ = harness_edges(time_us, workdir / "firmware_edges.csv", workdir / "eeprom.bin", leds=leds)
    return [np.rint(p).astype(np.int64) for p in per]
