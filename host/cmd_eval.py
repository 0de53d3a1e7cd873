"""``npulse eval SCENARIO... [--seeds N] [--json]`` and ``npulse eval --table1 [--markdown FILE]``.

SAR and MAR as the paper defines them, mean ± std over seeds B..B+N-1 (``--seed-base B``, default 0;
and, in a Table I row with several scenarios, over all of them), with ``wrong_ok`` and ``phantom_ok``
(ok messages that lie, ``host/receiver/score.py``) summed over the runs next to them. The seeds used
and the command line that produced a result are part of it.
"""

from __future__ import annotations

import sys
from dataclasses import replace

from npulse.protocol.auth import read_key_file
from npulse.protocol.errors import NpulseError

from . import evaluate as E
from .output import check_output_file, emit_json
from .sweep import fmt_eta, run_jobs


def mean_std_json(ms):
    """``{"mean": m, "std": s}`` for a (mean, std) pair (None stays None: not in the paper)."""
    return None if ms is None else {"mean": ms[0], "std": ms[1]}


def _json_row(row: dict) -> dict:
    return {k: (mean_std_json(v) if k in ("SAR", "MAR", "paper_SAR", "paper_MAR") else v) for k, v in row.items()}


def register(sub) -> None:
    p = sub.add_parser("eval", help="simulate, decode and score scenarios (SAR / MAR); --table1 for Table I")
    p.add_argument("scenarios", nargs="*", metavar="SCENARIO")
    p.add_argument("--seeds", type=int, default=3, help="seeds B..B+N-1 per scenario (default 3)")
    p.add_argument("--seed-base", type=int, default=0, metavar="B",
                   help="first seed B (default 0): e.g. --seed-base 1000 --seeds 10 runs seeds 1000..1009")
    p.add_argument("--duration", type=float, default=None, help="seconds per run (default: the scenario's)")
    p.add_argument("--detector", choices=("grid", "dbscan", "pointnet"), default="grid")
    p.add_argument("--table1", action="store_true", help="every row of the paper's Table I")
    p.add_argument("--markdown", metavar="FILE", help="with --table1: also write the table as markdown")
    p.add_argument("--jobs", type=int, default=1, help="runs in parallel: a local Dask cluster of N worker "
                   "processes (default 1: in this process); the results do not depend on it")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", default=None,
                   help="run on the Dask scheduler at this address instead (its workers need npulse installed)")
    p.add_argument("--codebook", metavar="FILE", help="codebook YAML for the simulated transmitter and the "
                   "receiver (default: paper-90), e.g. codebooks/fast/paper-90-tp500us.yaml")
    p.add_argument("--sensor-preset", metavar="NAME", help="simulator sensor bias preset (npulse simulate --help)")
    p.add_argument("--key-file", metavar="FILE", help="--codebook with link.auth: the key the simulated transmitter "
                   "signs with and the receiver verifies with (default: the all-zero key); SPEC.md 1, Authentication")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=run)


def _run_one(job):
    """One (scenario, seed) run, without its messages and truth (small enough to return from a process)."""
    name, seed, duration, detector, *more = job
    codebook, preset, key_hex = (more + [None, None, None])[:3]
    cb = None
    if codebook is not None:
        from npulse.protocol.codebook import load_codebook

        cb = load_codebook(codebook)
    r = E.run_scenario(name, seed, duration, codebook=cb, sensor_preset=preset, detector=detector,
                       auth_key=bytes.fromhex(key_hex) if key_hex else None)
    return replace(r, messages=[], truth={})


def lies(rs) -> dict:
    """``wrong_ok`` and ``phantom_ok`` summed over runs ``rs``."""
    return {"wrong_ok": sum(r.score.wrong_ok for r in rs), "phantom_ok": sum(r.score.phantom_ok for r in rs)}


def per_drone(rs) -> dict:
    """Several drones in view (issue 13): per body (0-based, as in the truth), summed over runs ``rs``:
    units sent / received (MAR), ``decoded`` (an ok message carried the content, naming any drone),
    ``attributed`` (... naming the right drone) and ``attribution`` = attributed / decoded in %.
    Empty when no run had several bodies."""
    out: dict = {}
    for r in rs:
        for body, d in r.score.per_drone.items():
            t = out.setdefault(str(body), {"messages_sent": 0, "messages_ok": 0, "decoded": 0, "attributed": 0})
            for k in t:
                t[k] += d[k]
    for t in out.values():
        t["attribution"] = 100.0 * t["attributed"] / t["decoded"] if t["decoded"] else float("nan")
    return out


def seeds_text(seeds: list[int]) -> str:
    return f"seeds {seeds[0]}..{seeds[-1]}" if len(seeds) > 1 else f"seed {seeds[0]}"


def _runs(names, seeds, duration, detector, progress, jobs=1, scheduler=None, codebook=None, sensor_preset=None,
          key_hex=None):
    """Every (scenario, seed) run for ``seeds`` (a list), in that order, on Dask (``host/sweep.py``):
    the results do not depend on ``jobs`` or ``scheduler``."""
    work = [(name, seed, duration, detector, codebook, sensor_preset, key_hex) for name in names for seed in seeds]
    return run_jobs(_run_one, work, jobs, scheduler, progress)


def run(args) -> int:
    if args.seeds < 1:
        raise NpulseError("--seeds must be >= 1")
    if args.seed_base < 0:
        raise NpulseError("--seed-base must be >= 0")
    if args.jobs < 1:
        raise NpulseError("--jobs must be >= 1")
    seeds = list(range(args.seed_base, args.seed_base + args.seeds))
    if not args.table1 and not args.scenarios:
        raise NpulseError("name at least one scenario (npulse simulate --list), or use --table1")
    if args.markdown and not args.table1:
        raise NpulseError("--markdown needs --table1")
    check_output_file(args.markdown, "--markdown")  # before the run, not after it
    if args.table1 and (args.codebook or args.sensor_preset):
        raise NpulseError("--codebook and --sensor-preset apply to named scenarios, not to --table1 (the paper's setup)")
    cmd = "npulse " + " ".join(sys.argv[1:]) if sys.argv and sys.argv[0].endswith("npulse") else None

    def progress(r, done=None, total=None, eta_s=None):
        eta = f"  [{done}/{total}, ETA {fmt_eta(eta_s)}]" if done is not None else ""
        print(f"  {r.scenario} seed {r.seed}: SAR {r.score.sar:6.2f} %  MAR {r.score.mar:6.2f} %  "
              f"wrong_ok {r.score.wrong_ok}  phantom_ok {r.score.phantom_ok}  "
              f"({r.events:,} events, sim {r.sim_s:.1f} s, decode {r.decode_s:.1f} s){eta}", file=sys.stderr)

    if not args.table1:
        if args.codebook:  # fail before any run on a bad file (file:line)
            from npulse.protocol.codebook import load_codebook

            load_codebook(args.codebook)
        if args.sensor_preset:
            from .sim.presets import preset_overrides

            preset_overrides(args.sensor_preset)
        results = _runs(args.scenarios, seeds, args.duration, args.detector, progress, args.jobs,
                        args.scheduler, args.codebook, args.sensor_preset,
                        read_key_file(args.key_file).hex() if args.key_file else None)
        for name in args.scenarios:
            rs = [r for r in results if r.scenario == name]
            sar, mar = E.mean_std([r.score.sar for r in rs]), E.mean_std([r.score.mar for r in rs])
            if args.json:
                emit_json({"scenario": name, "seeds": seeds, "SAR": mean_std_json(sar),
                           "MAR": mean_std_json(mar), **lies(rs), **({"per_drone": per_drone(rs)} if per_drone(rs) else {}),
                           "detector": args.detector, "codebook": args.codebook,
                           "sensor_preset": args.sensor_preset, "runs": [r.to_dict() for r in rs]})
            else:
                lie = lies(rs)
                print(f"{name:<22} SAR {E.fmt_pm(sar):>16} %   MAR {E.fmt_pm(mar):>16} %   wrong_ok {lie['wrong_ok']}"
                      f"   phantom_ok {lie['phantom_ok']}   {seeds_text(seeds)}")
                for body, t in per_drone(rs).items():
                    print(f"  drone body {body}: {t['messages_ok']} of {t['messages_sent']} transmissions received, "
                          f"attributed right {t['attributed']} of {t['decoded']} decoded ({t['attribution']:.2f} %)")
        return 0
    rows = []
    every = [name for row in E.TABLE1 for name in row.scenarios]
    done = {(r.scenario, r.seed): r for r in _runs(every, seeds, args.duration, args.detector, progress, args.jobs,
                                                          args.scheduler)}
    for row in E.TABLE1:
        rs = [done[(name, seed)] for name in row.scenarios for seed in seeds]
        sar, mar = E.mean_std([r.score.sar for r in rs]), E.mean_std([r.score.mar for r in rs])
        rows.append({"row": row.label, "scenarios": list(row.scenarios), "seeds": seeds, "SAR": sar, "MAR": mar,
                     **lies(rs),
                     "paper_SAR": row.paper_sar, "paper_MAR": row.paper_mar,
                     "meets_paper": bool(sar[0] >= row.paper_sar[0] and (row.paper_mar is None or mar[0] >= row.paper_mar[0])),
                     "runs": [r.to_dict() for r in rs]})
        if args.json:
            emit_json(_json_row(rows[-1]))
        else:
            print(f"{row.label:<32} SAR {E.fmt_pm(sar):>16} (paper {E.fmt_pm(row.paper_sar)})   "
                  f"MAR {E.fmt_pm(mar):>16} (paper {E.fmt_pm(row.paper_mar)})   wrong_ok {rows[-1]['wrong_ok']}"
                  f"   phantom_ok {rows[-1]['phantom_ok']}   {seeds_text(seeds)}")
    if args.markdown:
        lines = [f"Seeds {seeds[0]}..{seeds[-1]} per scenario, detector {args.detector}, duration "
                 f"{args.duration or 'per scenario'} s. Produced by `{cmd or 'npulse eval --table1'}`.", "",
                 "| row | scenarios | SAR % (ours) | SAR % (paper) | MAR % (ours) | MAR % (paper) | wrong_ok | phantom_ok |",
                 "|---|---|---|---|---|---|---|---|"]
        for r in rows:
            sc = r["scenarios"][0] if len(r["scenarios"]) == 1 else f"{r['scenarios'][0]} .. {r['scenarios'][-1]}"
            lines.append(f"| {r['row']} | {sc} | {E.fmt_pm(r['SAR'])} | {E.fmt_pm(r['paper_SAR'])} | "
                         f"{E.fmt_pm(r['MAR'])} | {E.fmt_pm(r['paper_MAR'])} | {r['wrong_ok']} | {r['phantom_ok']} |")
        with open(args.markdown, "w", encoding="utf-8") as fh:
            fh.write("\n".join(lines) + "\n")
        print(f"wrote {args.markdown}", file=sys.stderr)
    return 0
