"""The receiver's per-step cost on a sparse stream (4 LEDs sending mode-1 values, 2 kHz of noise:
``tests/receiver_synth.py``): wall ms per step run, in total and per stage (``Receiver.profile``).

    .venv/bin/python tools/receiver_floor.py          # add any argument for a cProfile listing
"""

import cProfile
import pstats
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from receiver_synth import render  # noqa: E402

from npulse.host.receiver import Receiver  # noqa: E402
from npulse.protocol import messages  # noqa: E402
from npulse.protocol.generated import Paper90Codec  # noqa: E402
from npulse.protocol.timeline import build_timeline  # noqa: E402

CB = Paper90Codec.codebook()
trs = [messages.mode1_value(CB, "gyroscope", "x", 0.258)] * 6
ev = render(build_timeline(CB, trs).edges, [(400, 300), (480, 300), (400, 380), (470, 390)], seed=1, noise_hz=2000)
Receiver(CB).feed(ev[:20000])  # compile the kernels first
rx = Receiver(CB)
rx.profile()
a = time.perf_counter()
rx.feed(ev)
rx.flush()
w = time.perf_counter() - a
n = rx.stats["steps_run"]
print(f"{ev.size} events, {n} steps run: {w / n * 1e3:.3f} ms/step;",
      ", ".join(f"{k} {v / n * 1e3:.3f}" for k, v in rx.stage_s.items()))
if len(sys.argv) > 1:
    rx = Receiver(CB)
    pr = cProfile.Profile()
    pr.enable()
    rx.feed(ev)
    rx.flush()
    pr.disable()
    pstats.Stats(pr).sort_stats("tottime").print_stats(25)
