"""SAR / MAR / wrong_ok / phantom_ok (as ``npulse eval``) plus the ghost count of each run, as JSON lines.

    python tools/eval_ghosts.py uav-mode2-near-props uav-mode2-body --seed-base 1000 --seeds 5 \
        --duration 2.0 --jobs 2 -o runs.jsonl

Each run is ``npulse.host.evaluate.run_scenario`` (what ``npulse eval`` runs); its messages go through
``host/ghosts.GhostFilter`` in order, as ``npulse decode`` prints them: ``ghosts`` counts the not-ok
messages on tracks that had carried no ok message (hidden by default), ``ghosts_printed`` what the
default output (no ``--all``) prints of them (0 by that rule). Measurement tool: no receiver change.
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor


def one(job):
    name, seed, duration = job
    from npulse.host.evaluate import run_scenario
    from npulse.host.ghosts import GhostFilter

    r = run_scenario(name, seed, duration)
    g = GhostFilter(show_all=False)
    printed_ghosts = 0
    for m in r.messages:
        before = g.ghosts
        kept = g.keep(m)
        printed_ghosts += int(kept and g.ghosts > before)
    tr = r.truth
    return {"scenario": name, "seed": seed, "duration_s": r.duration_s, **r.score.to_dict(),
            "ghosts": g.ghosts, "ghosts_by_status": g.summary()["by_status"], "ghosts_printed": printed_ghosts,
            "messages": len(r.messages), "events": r.events, "sim_s": round(r.sim_s, 1),
            "decode_s": round(r.decode_s, 1), "sensor_preset": tr.get("sensor_preset"),
            "sensor_drawn": tr.get("sensor_drawn"), "altitude_m": tr["rig"]["altitude_m"],
            "blade_px_median": [d and d["median"] for d in tr["leds"].get("blade_px", [])],
            "event_counts": tr["event_counts"]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="+")
    ap.add_argument("--seed-base", type=int, default=1000)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--duration", type=float, default=None)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("-o", "--output", required=True)
    a = ap.parse_args(argv)
    jobs = [(n, s, a.duration) for s in range(a.seed_base, a.seed_base + a.seeds) for n in a.scenarios]
    with open(a.output, "a", encoding="utf-8") as fh, ProcessPoolExecutor(a.jobs) as ex:
        for res in ex.map(one, jobs):
            fh.write(json.dumps(res) + "\n")
            fh.flush()
            print(f"{res['scenario']} seed {res['seed']}: SAR {res['SAR']:.2f} MAR {res['MAR']:.2f} wrong_ok "
                  f"{res['wrong_ok']} phantom_ok {res['phantom_ok']} ghosts {res['ghosts']}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
