"""Airtime overhead of the checked framing (issue 13): paper-90 vs paper-90-checked, per copy.

Usage: python benchmarks/check_overhead.py [--seed 13] [--n 5000]. Random mode-1 values (float5 over
1e-9..9.99e9, random sensor and axis), every LED ID, random predefined messages; prints the ratio of
summed copy durations (``timeline.message_duration_us``, dynamic scheme) minus one, and the seed.
"""

from __future__ import annotations

import argparse
import random
from pathlib import Path

from npulse.protocol import messages, timeline
from npulse.protocol.codebook import load_codebook

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=13)
    ap.add_argument("--n", type=int, default=5000)
    a = ap.parse_args()
    p = load_codebook(ROOT / "codebooks" / "paper-90.yaml")
    c = load_codebook(ROOT / "codebooks" / "paper-90-checked.yaml")
    rng = random.Random(a.seed)
    pre = [s.name for s in p.symbols if s.kind == "message"]

    def mode1():
        v = rng.uniform(1, 9.99) * 10 ** rng.randint(-9, 9) * rng.choice([-1, 1])
        return messages.mode1_value(p, rng.randint(1, 6), rng.choice("xyz"), v).per_led[0]

    kinds = {"mode-1 value": mode1, "LED ID": lambda: (f"LED_{rng.randint(1, 4)}",),
             "predefined": lambda: (rng.choice(pre),)}
    for label, gen in kinds.items():
        base = checked = 0
        for _ in range(a.n):
            names = gen()
            base += timeline.message_duration_us(p, names)
            checked += timeline.message_duration_us(c, names)
        print(f"seed={a.seed} n={a.n} {label}: overhead per copy {100 * (checked / base - 1):.1f} %")


if __name__ == "__main__":
    main()
