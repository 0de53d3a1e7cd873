"""``npulse simulate`` and ``npulse calibrate`` (wired into host/cli.py via ``register``)."""

from __future__ import annotations

import json
import sys

from .errors import SimError


def register(sub) -> None:
    p = sub.add_parser(
        "simulate", help="simulate an event camera watching the LEDs (EVT 3.0 RAW + ground truth JSON)",
        description="Simulate a scenario of the paper's Table I and write the events as EVT 3.0 RAW to "
                    "OUT.raw and the ground truth (messages, LED edges, LED image positions, UAV pose, "
                    "every parameter, the seed) to OUT.json. Deterministic by (scenario, seed, duration).")
    p.add_argument("scenario", nargs="?", help="scenario name (see --list)")
    p.add_argument("--list", action="store_true", help="list the scenarios, one per line")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="simulated seconds (default: the scenario's)")
    p.add_argument("--edges", metavar="FILE.csv",
                   help="LED edges (led,t_us,level) recorded from the firmware emulator instead of the "
                        "scenario's message schedule")
    p.add_argument("--codebook", metavar="FILE", help="codebook YAML whose link timing and symbols the LEDs "
                   "send (default: the built-in paper-90), e.g. codebooks/fast/paper-90-tp100us.yaml")
    p.add_argument("--sensor-preset", metavar="NAME", help="sensor bias preset applied on top of the "
                   "scenario's biases: " + ", ".join(_preset_names()) + " (host/sim/presets.py)")
    p.add_argument("-o", "--output", metavar="OUT.raw", help="event file to write (EVT 3.0)")
    p.add_argument("--json", action="store_true", help="print the run summary as JSON")
    p.set_defaults(func=cmd_simulate)

    c = sub.add_parser(
        "calibrate", help="compare the simulator with the real EVK4 reference measurement",
        description="Simulate the EVK4 reference setup (UV LEDs blinking as a square wave at 13 "
                    "distances x 12 frequencies, rotation 0 and 45 deg) and print simulated vs "
                    "measured events per blink period, their ratio and, for rows off by more than 2x, "
                    "the reason.")
    c.add_argument("--report", action="store_true", help="print the side-by-side table (the default)")
    c.add_argument("--json", action="store_true", help="print the report as JSON")
    c.add_argument("--markdown", metavar="FILE", help="also write the report as a Markdown table")
    c.add_argument("--reference", metavar="CSV", help="the reference CSV (default: the copy shipped with npulse, tests/data/reference)")
    c.add_argument("--quick", action="store_true", help="60 rows only (rotation 0 at 1, 2, 3, 5 m; 45 at 2 m)")
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--sensor-preset", metavar="NAME", help="simulate the reference with this bias preset "
                   "(its tau_fo, k_pr, refractory, thresholds) and summarise the 500 Hz - 30 kHz rows apart")
    c.add_argument("--fit", action="store_true", help="re-fit the global constants first (slow)")
    c.set_defaults(func=cmd_calibrate)


def _preset_names() -> list[str]:
    from .presets import preset_names

    return preset_names()


def cmd_simulate(args) -> int:
    from .scenarios import list_scenarios

    if args.list:
        for name, desc in list_scenarios():
            print(f"{name:18s} {desc}")
        return 0
    if not args.scenario:
        raise SimError("give a scenario name (npulse simulate --list names them)")
    if not args.output:
        raise SimError("give the output file: -o OUT.raw")
    from .engine import truth_path, write_simulation

    cb = None
    if args.codebook:
        from npulse.protocol.codebook import load_codebook

        cb = load_codebook(args.codebook)
    if args.sensor_preset is not None:
        from .presets import preset_overrides

        preset_overrides(args.sensor_preset)  # unknown name: SimError before any work
    truth = write_simulation(args.scenario, args.seed, args.duration, args.output, edges=args.edges,
                             codebook=cb, sensor_preset=args.sensor_preset)
    n = truth["events_file"]["count"]
    dur = truth["duration_us"] / 1e6
    summary = {"events_file": args.output, "truth_file": str(truth_path(args.output)),
               "scenario": truth["scenario"], "seed": truth["seed"], "duration_s": dur, "events": n,
               "codebook": truth["codebook"]["name"], "sensor_preset": truth["sensor_preset"],
               "event_rate_hz": round(n / dur), "transmissions": len(truth["transmissions"]),
               "by_source": {k: v for k, v in truth["event_counts"].items() if k != "total"}}
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"wrote {args.output}: {n} events in {dur:g} s ({n / dur / 1e6:.2f} Mev/s), "
              f"{summary['transmissions']} transmissions; ground truth {summary['truth_file']}")
    return 0


def cmd_calibrate(args) -> int:
    from . import calibrate as cal

    constants = None
    if args.fit:
        best = cal.fit(args.reference, verbose=not args.json)
        constants = {k: best[k] for k in cal.CONSTANTS}

    def progress(i, n):
        if sys.stderr.isatty():
            print(f"\rcalibrate: {i}/{n} rows", end="" if i < n else "\n", file=sys.stderr)

    rep = cal.calibrate_report(args.reference, seed=args.seed, quick=args.quick, constants=constants,
                               progress=progress, sensor_preset=args.sensor_preset)
    if args.markdown:
        try:
            with open(args.markdown, "w", encoding="utf-8") as f:
                f.write(cal.format_markdown(rep))
        except OSError as e:
            raise SimError(f"{args.markdown}: cannot write: {e.strerror or e}") from None
    if args.json:
        print(json.dumps(rep))
    else:
        print(cal.format_text(rep))
    return 0
