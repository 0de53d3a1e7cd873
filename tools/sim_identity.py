"""The simulator's output as hashes, per dense-sweep configuration (issue 13's ``check_runs.py --dense``).

Usage: python tools/sim_identity.py [--seconds 1.5] [--seed 1515000] [--configs a,b] [--profile] -o out.json

For each configuration of ``benchmarks/check_runs.py`` (as ``--dense`` builds it: ``densify`` with the
run's seed, the configuration's codebook and sensor preset) it simulates ``--seconds`` and records
SHA-256 of the event arrays (x, y, t, p, each as its bytes, in order) and of the truth (JSON with
sorted keys), the event count and the simulation's CPU time (``time.process_time``). Run it with the
interpreter of the tree to check (its npulse and its benchmarks/check_runs.py are used); two trees
simulate the same thing when every hash is equal.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from pathlib import Path


def _check_runs():
    import npulse.host.sim as sim

    root = Path(sim.__file__).resolve().parents[2]
    sys.path.insert(0, str(root / "benchmarks"))
    import check_runs

    return root, check_runs


def run(name: str, seed: int, seconds: float, profile: bool = False) -> dict:
    import numpy as np

    from npulse.host.sim.engine import World

    root, cr = _check_runs()
    scn, cb, preset, _ = cr.configs()[name]
    scn = cr.densify(scn, cb, name, seed)
    c0 = time.process_time()
    w = World(scn, seed, seconds, codebook=cb, sensor_preset=preset)
    c1 = time.process_time()
    prof = None
    if profile:
        import cProfile
        import pstats

        pr = cProfile.Profile()
        pr.enable()
    chunks = list(w.iter_events())
    c2 = time.process_time()
    if profile:
        pr.disable()
        import io

        s = io.StringIO()
        pstats.Stats(pr, stream=s).sort_stats("tottime").print_stats(14)
        prof = s.getvalue()
    truth = w.truth()
    ev = np.concatenate(chunks) if chunks else np.zeros(0, dtype=chunks[0].dtype if chunks else None)
    h = hashlib.sha256()
    for f in ("x", "y", "t", "p"):
        h.update(np.ascontiguousarray(ev[f]).tobytes())
    th = hashlib.sha256(json.dumps(truth, sort_keys=True).encode()).hexdigest()
    out = {"config": name, "seed": seed, "seconds": seconds, "events": int(ev.size), "events_sha256": h.hexdigest(),
           "truth_sha256": th, "init_cpu_s": round(c1 - c0, 3), "sim_cpu_s": round(c2 - c1, 3), "tree": str(root)}
    if prof:
        out["profile"] = prof
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=1.5)
    ap.add_argument("--seed", type=int, default=1515000, help="seed of the first configuration; +1 per next")
    ap.add_argument("--configs", default=None, help="comma-separated (default: all of check_runs.configs())")
    ap.add_argument("--profile", action="store_true", help="cProfile of the event loop (printed)")
    ap.add_argument("-o", "--output", default=None, help="JSON list of the results")
    a = ap.parse_args()
    _, cr = _check_runs()
    names = a.configs.split(",") if a.configs else list(cr.configs())
    res = []
    for i, n in enumerate(names):
        r = run(n, a.seed + i, a.seconds, a.profile)
        res.append(r)
        print(f"{n:22s} seed={r['seed']} ev={r['events']:9d} ev={r['events_sha256'][:12]} "
              f"truth={r['truth_sha256'][:12]} cpu={r['sim_cpu_s']:.2f} s", flush=True)
        if a.profile:
            print(r["profile"])
    if a.output:
        Path(a.output).write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
