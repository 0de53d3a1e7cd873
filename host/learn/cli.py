"""``npulse train-detector``: train the learned LED detector on simulated windows (needs torch).

    npulse train-detector [--scenarios uav,lab] [--sim-seeds 1,2,3] [--duration 3] [--epochs 20]
                          [--seed 0] [--cache windows.npz] -o weights.npz

``--scenarios``: comma-separated scenario names, or the groups ``uav`` (uav-mode1/2/3) and ``lab``
(indoor-dark, indoor-lamps, outdoor-d2 .. d15 every 2 m). The committed ``host/learn/pointnet-leds.npz``
was made by the defaults. ``--cache`` keeps the windows (point sets + truth) so a second run skips
the simulation.
"""

from __future__ import annotations

import os
import sys

from .errors import LearnError


def register(sub) -> None:
    p = sub.add_parser("train-detector", help="train the PointNet LED detector on simulated data (needs torch)")
    p.add_argument("--scenarios", default="uav,lab", help="scenario names or groups uav, lab (comma-separated)")
    p.add_argument("--sim-seeds", default="1,2,3,4", help="simulator seeds (comma-separated)")
    p.add_argument("--duration", type=float, default=3.0, help="seconds simulated per scenario and seed")
    p.add_argument("--stride", type=int, default=3, help="a window every STRIDE 5-ms steps")
    p.add_argument("--n-points", type=int, default=256, help="points per window")
    p.add_argument("--epochs", type=int, default=20)
    p.add_argument("--seed", type=int, default=0, help="training seed (initialisation, batches, augmentation)")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's)")
    p.add_argument("--cache", default=None, metavar="FILE", help="windows cache (.npz): read if present, else written")
    p.add_argument("-o", "--output", required=True, metavar="WEIGHTS.npz")
    p.set_defaults(func=run)


def _ints(text: str, what: str) -> list[int]:
    try:
        out = [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise LearnError(f"{what} must be comma-separated integers, got {text!r}") from None
    if not out:
        raise LearnError(f"no {what} given")
    return out


def run(args) -> int:
    from .data import parse_scenarios
    from .model import require_torch
    from .train import Dataset, build_dataset, train, write_weights

    require_torch()
    if args.epochs < 1:
        raise LearnError("--epochs must be at least 1")
    if args.n_points < 8:
        raise LearnError("--n-points must be at least 8")
    scenarios = parse_scenarios(args.scenarios)
    seeds = _ints(args.sim_seeds, "simulator seeds")

    def say(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    if args.cache and os.path.exists(args.cache):
        ds = Dataset.load(args.cache)
        say(f"{args.cache}: {len(ds)} windows")
    else:
        ds = build_dataset(scenarios, seeds, args.duration, args.stride, args.n_points, progress=say)
        if args.cache:
            ds.save(args.cache)
    arrays = train(ds, epochs=args.epochs, seed=args.seed, threads=args.threads, progress=say,
                   extra_meta={"scenarios": scenarios, "sim_seeds": seeds, "duration_s": args.duration,
                               "stride": args.stride})
    write_weights(arrays, args.output)
    print(f"wrote {args.output} ({os.path.getsize(args.output)} bytes, {len(ds)} windows, {args.epochs} epochs)")
    return 0
