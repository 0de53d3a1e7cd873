"""Airtime cost of the authenticated framing (issue 13 item 4): paper-90-checked vs paper-90-auth,
per copy, and a forgery count: random counter and tag symbols on random messages through the
reference decoder's tag check.

Usage: python benchmarks/auth_overhead.py [--seed 13] [--n 5000] [--forgeries 200000]. Random mode-1
values (float5 over 1e-9..9.99e9, random sensor and axis), every LED ID, random predefined messages,
each signed with a random key and a random 24-bit counter; prints the mean copy duration
(``timeline.message_duration_us``, dynamic scheme) of both codebooks, the ratio minus one, and the
number of random forgeries (uniform counter and tag symbols) whose tag matched (expected n / 2^24).
"""

from __future__ import annotations

import argparse
import random
from pathlib import Path

from npulse.protocol import auth, messages, timeline
from npulse.protocol.codebook import load_codebook

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=13)
    ap.add_argument("--n", type=int, default=5000)
    ap.add_argument("--forgeries", type=int, default=200_000)
    a = ap.parse_args()
    c = load_codebook(ROOT / "codebooks" / "paper-90-checked.yaml")
    s = load_codebook(ROOT / "codebooks" / "paper-90-auth.yaml")
    A = s.link.auth
    rng = random.Random(a.seed)
    pre = [x.name for x in c.symbols if x.kind == "message"]

    def mode1():
        v = rng.uniform(1, 9.99) * 10 ** rng.randint(-9, 9) * rng.choice([-1, 1])
        return messages.mode1_value(c, rng.randint(1, 6), rng.choice("xyz"), v).per_led[0]

    kinds = {"mode-1 value": mode1, "LED ID": lambda: (f"LED_{rng.randint(1, 4)}",),
             "predefined": lambda: (rng.choice(pre),)}
    for label, gen in kinds.items():
        base = signed = 0
        for _ in range(a.n):
            names = gen()
            key = bytes(rng.randrange(256) for _ in range(32))
            base += timeline.message_duration_us(c, names)
            signed += timeline.message_duration_us(s, auth.sign_names(s, names, key, rng.randrange(1 << 24)))
        print(f"seed={a.seed} n={a.n} {label}: mean copy {base / a.n / 1000:.1f} ms checked, "
              f"{signed / a.n / 1000:.1f} ms authenticated: +{100 * (signed / base - 1):.1f} % per copy")
    key = bytes(rng.randrange(256) for _ in range(32))
    hits = 0
    for _ in range(a.forgeries):
        counts = [s.symbol(n).pulses for n in gen()] if rng.random() < 0.5 else [s.symbol(n).pulses for n in mode1()]
        counter = rng.randrange(1 << A.counter_bits)
        forged = [rng.randint(1, A.max_pulses) for _ in range(A.tag_symbols)]
        want = auth.auth_counts(key, A, s.fingerprint, counter, counts)[A.counter_symbols:]
        hits += forged == want
    print(f"seed={a.seed} forgeries={a.forgeries}: {hits} accepted (expected {a.forgeries / 2 ** A.tag_bits:.4f})")


if __name__ == "__main__":
    main()
