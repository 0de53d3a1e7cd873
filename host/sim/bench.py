"""Simulator speed: ``bench_sim(scenario, seconds)`` -> sim-seconds per wall-second, events/s.

Run it as ``python -m npulse.host.sim.bench [SCENARIO ...] [--seconds S] [--no-write]``.
The measured run includes writing EVT 3.0 to a temporary file (``write=True``), as
``npulse simulate`` does. The first call in a process also pays numba's cache load (reported
separately as ``init_s``, which includes building the scene).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import tempfile
import time

from .engine import World


def bench_sim(scenario: str, seconds: float = 2.0, seed: int = 0, write: bool = True) -> dict:
    t0 = time.perf_counter()
    w = World(scenario, seed, seconds)
    t1 = time.perf_counter()
    n = 0
    if write:
        from npulse.host.events.evt3write import Evt3Writer

        fd, path = tempfile.mkstemp(suffix=".raw")
        os.close(fd)
        try:
            with Evt3Writer(path, geometry=(w.cam.width, w.cam.height)) as wr:
                for ev in w.iter_events():
                    wr.write(ev)
                    n += ev.size
            size = os.path.getsize(path)
        finally:
            os.unlink(path)
    else:
        for ev in w.iter_events():
            n += ev.size
        size = None
    t2 = time.perf_counter()
    wall = t2 - t1
    return {
        "scenario": w.scn.name, "seed": seed, "sim_seconds": seconds, "init_s": round(t1 - t0, 3),
        "wall_s": round(wall, 3), "realtime_factor": round(seconds / wall, 3),
        "events": n, "events_per_sim_second": round(n / seconds),
        "events_per_wall_second": round(n / wall), "raw_bytes": size,
        "by_source": dict(w.counts), "altitude_m": w.altitude_m,
        "max_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m npulse.host.sim.bench")
    ap.add_argument("scenarios", nargs="*", default=["uav-mode1", "uav-mode2", "uav-mode3", "uav-mode2-ascii"])
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-write", action="store_true")
    a = ap.parse_args(argv)
    for s in a.scenarios:
        print(json.dumps(bench_sim(s, a.seconds, a.seed, not a.no_write)), flush=True)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
