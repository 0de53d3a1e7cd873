"""One-off simavr check of the transmitter-ID header (issue 13; not collected by pytest: an AVR build
with another codebook takes minutes). Build the real ELF with paper-90-drones and drone ID 3, then run:

    rm -rf /tmp/fwd && mkdir -p /tmp/fwd && cp -r firmware/arduino/npulse_tx /tmp/fwd/
    .venv/bin/python -c "from npulse.protocol import codegen; from npulse.protocol.codebook import load_codebook; \
      cb = load_codebook('codebooks/paper-90-drones.yaml'); d = '/tmp/fwd/npulse_tx/src/generated/'; \
      open(d + codegen.CPP_HEADER, 'w').write(codegen.cpp_header(cb, 'codebooks/paper-90-drones.yaml')); \
      open(d + codegen.CPP_SOURCE, 'w').write(codegen.cpp_source(cb, 'codebooks/paper-90-drones.yaml'))"
    make -s firmware simavr-harness FW_SKETCH=/tmp/fwd/npulse_tx FW_BUILD=/tmp/fwd/build FW_DEFINES=-DNPULSE_DRONE_ID=3
    .venv/bin/python tests/firmware/tools/drone_simavr_check.py /tmp/fwd/build/npulse_tx.elf

It compares the ELF's LED edges in simavr with the Python timeline (drone 3), within 10 µs, for the
dynamic and the fixed scheme, and decodes them with the reference decoder.
"""

import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import fwsim  # noqa: E402

from npulse.protocol.codebook import load_codebook  # noqa: E402
from npulse.protocol.decoder import decode_edges  # noqa: E402
from npulse.protocol.messages import Transmission  # noqa: E402
from npulse.protocol.timeline import build_timeline  # noqa: E402

CB = load_codebook(fwsim.ROOT / "codebooks" / "paper-90-drones.yaml")
P = CB.link.leds


def main(elf: str) -> int:
    trs = [Transmission(tuple(("LOW_BATTERY",) for _ in range(P))),
           Transmission((("1", "1", "4", "2", "5", "8", "1"),) * P),
           Transmission((("LED_1",), ("2", "4", "3", "1", "2", "1"), ("EMERGENCY_LANDING",), ("A", "B", "C")))]
    rec = b"".join(fwsim.rec_per_led([[CB.index_of[n] for n in m] for m in tr.per_led]) for tr in trs)
    for scheme in ("dynamic", "fixed"):
        tl = build_timeline(CB, trs, scheme=scheme, drone=3)
        with tempfile.TemporaryDirectory() as d:
            sim = fwsim.run_harness(Path(d), int(tl.end_us) + 50_000,
                                    eeprom=fwsim.script_bytes(fwsim.rec_scheme(scheme) + rec), elf=Path(elf))
        worst = fwsim.compare_edges(sim.per_led, list(tl.edges), 10.0)
        res = decode_edges(CB, [np.rint(e).astype(np.int64) for e in sim.per_led], scheme)
        print(scheme, "edges", sum(len(e) for e in sim.per_led), "worst deviation", round(worst, 2), "us; decoded",
              sorted({(m.status, m.drone, m.symbols) for m in res.messages}))
        assert all(m.status == "ok" and m.drone == 3 for m in res.messages)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
