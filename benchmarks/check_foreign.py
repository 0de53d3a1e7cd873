"""Which undetected timed copies of a ``check_runs.py`` file are another LED's correct copy (issue 13).

Usage: python benchmarks/check_foreign.py docs/check/runs-1515000.jsonl.gz [--configs uav-60m-mode2,...] [--json]

``check_runs.py`` matches a decoded group to the LED nearest to its track at the group's first copy;
a track that moved to a neighbouring LED (LEDs 7-15 px apart at 60 m) then shows that LED's correct
copies as count errors of the first one. For every timed undetected copy recorded with detail
(``timed_undetected_detail``: its counts, the matched LED's sent counts), the run's schedule is
rebuilt (the simulator's ``World`` with the run's configuration, seed and duration; no events are
simulated) and the copy's data counts are looked for among every LED's transmitted copies: *foreign*
when another LED sent exactly those counts within ``--window-us`` of the copy's start.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))


def foreign_copies(r: dict, window_us: int = 300_000) -> list[dict]:
    """The run's timed undetected copies, each with ``foreign``: another LED sent its data counts
    within ``window_us`` of its start (``sent_by``: up to three such copies, LED and start offset)."""
    import check_runs
    from npulse.host.sim.engine import World

    det = r.get("timed_undetected_detail") or []
    if not det:
        return []
    scn, cb, preset, _ = check_runs.configs()[r["config"]]
    if r.get("dense"):
        scn = check_runs.densify(scn, cb, r["config"], r["seed"])
    w = World(scn, r["seed"], r["duration_s"], codebook=cb, sensor_preset=preset)
    copies = w.timeline.copies if w.timeline is not None else [c for tl in w.timelines for c in tl.copies]
    out = []
    for d in det:
        data = list(d["counts"][:-1])  # without the check symbol
        same = [(c.led, c.start_us - d["start_us"]) for c in copies
                if c.led != d["led"] and [cb.by_name[s].pulses for s in c.symbols] == data
                and abs(c.start_us - d["start_us"]) <= window_us]
        out.append({"config": r["config"], "seed": r["seed"], "led": d["led"], "start_us": d["start_us"],
                    "counts": d["counts"], "sent": d["sent"], "foreign": bool(same),
                    "sent_by": [{"led": l, "dt_us": int(dt)} for l, dt in same[:3]]})
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("file")
    ap.add_argument("--configs", default="", help="comma-separated (default: every configuration)")
    ap.add_argument("--window-us", type=int, default=300_000)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    want = set(filter(None, a.configs.split(",")))
    rows, total, foreign = [], {}, {}
    from check_summary import read

    try:
        runs = list(read([a.file]))
    except (OSError, ValueError) as exc:
        raise SystemExit(f"check_foreign: error: {exc}")
    for r in runs:
        if want and r["config"] not in want:
            continue
        for row in foreign_copies(r, a.window_us):
            rows.append(row)
            total[row["config"]] = total.get(row["config"], 0) + 1
            foreign[row["config"]] = foreign.get(row["config"], 0) + row["foreign"]
    summary = {k: {"undetected": total[k], "foreign": foreign[k]} for k in total}
    if a.json:
        print(json.dumps({"file": a.file, "window_us": a.window_us, "per_config": summary, "copies": rows}))
    else:
        for k, v in summary.items():
            print(f"{k}: {v['foreign']} of {v['undetected']} undetected timed copies are another LED's copy "
                  f"sent within {a.window_us} us")


if __name__ == "__main__":
    main()
