"""Measure the UART receive rings and the main loop at t_p = 100 µs with both UARTs at line rate (issue
14; firmware/README.md "nothing is lost"): the t_p 100 µs runs of test_firmware_fast_link.py on
(1) the NPULSE_RING_REPORT build (STATUS reports the rings' high-water marks: mag_overflows = UART0,
fc_stale = UART1, mav_filtered = UART0 bytes lost) and (2) the NPULSE_ISR_PROBE build, PB4 toggling
once per main-loop pass (the longest pass). Simulated cycles do not depend on the machine's load.

    .venv/bin/python tests/firmware/tools/uart_rings.py [SEED ...]     (default: 1410 1411)
"""

from __future__ import annotations

import csv
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import fwsim  # noqa: E402
import test_firmware_fast_link as T  # noqa: E402


def main(seeds: list[int]) -> None:
    fwsim.make("firmware", "FW_BUILD=build/firmware-ringreport", "FW_DEFINES=-DNPULSE_RING_REPORT", "simavr-harness")
    fwsim.make("firmware", "FW_BUILD=build/firmware-probe", "FW_DEFINES=-DNPULSE_ISR_PROBE")
    report = fwsim.ROOT / "build" / "firmware-ringreport" / "npulse_tx.elf"
    probe = fwsim.ROOT / "build" / "firmware-probe" / "npulse_tx.elf"
    orig = fwsim.run_harness
    passes: list[float] = []

    def with_pb4(tmp, time_us, eeprom=None, leds=4, extra=None, elf=fwsim.ELF):
        r = orig(tmp, time_us, eeprom=eeprom, leds=leds, extra=extra, elf=elf)
        subprocess.run([str(fwsim.HARNESS), str(elf), "--time-us", str(time_us), "--eeprom", str(tmp / "eeprom.bin"),
                        "--port", "B", "--leds", "8", "--csv", str(tmp / "pb.csv"), "--cycles", "--quiet",
                        *(extra or [])], check=True, capture_output=True)
        c = [int(x["cycle"]) for x in csv.DictReader(open(tmp / "pb.csv")) if x["led"] == "4"]
        passes.append(max(b - a for a, b in zip(c, c[1:])) / 16000)
        return r

    for seed in seeds:
        _, st, *_ = T.run_tp100(Path(tempfile.mkdtemp()), T.TP100, report, seed)
        T.fwsim.run_harness = with_pb4
        worst, *_ = T.run_tp100(Path(tempfile.mkdtemp()), T.TP100, probe, seed)
        T.fwsim.run_harness = orig
        print(f"seed {seed}: UART0 ring worst fill {st['mag_overflows']} of 1023, lost {st['mav_filtered']}; "
              f"UART1 ring worst fill {st['fc_stale']} of 511, lost {st['mav_overrun']}; "
              f"longest main-loop pass {passes[-1]:.2f} ms; worst edge deviation {worst} us (probe build)")


if __name__ == "__main__":
    main([int(a) for a in sys.argv[1:]] or [1410, 1411])
