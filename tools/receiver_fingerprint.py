"""Every message of a set of simulated runs as JSON lines, plus a SHA-256 over them: the check that a
change of the receiver changes no result ("behaviour unchanged").

    python tools/receiver_fingerprint.py -o before.jsonl      # then, after the change:
    python tools/receiver_fingerprint.py -o after.jsonl && cmp before.jsonl after.jsonl

Each run is ``npulse.host.evaluate.run_scenario(name, seed, duration)`` (the simulator streamed into
the receiver); a line per message (``Message.to_dict``), then one per run with its SAR / MAR and the
receiver's stats.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys

DEFAULT = ("indoor-lamps:0", "outdoor-d12:1", "uav-mode1:0", "uav-mode1:3", "uav-mode2:1", "uav-mode2:4",
           "uav-mode3:2", "uav-mode3:5", "uav-mode2-ascii:0")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="*", default=list(DEFAULT), metavar="SCENARIO:SEED")
    ap.add_argument("--duration", type=float, default=3.0)
    ap.add_argument("-o", "--output", required=True)
    args = ap.parse_args(argv)
    from npulse.host.evaluate import run_scenario

    h = hashlib.sha256()
    with open(args.output, "w", encoding="utf-8") as fh:
        for spec in args.runs:
            name, seed = spec.rsplit(":", 1)
            r = run_scenario(name, int(seed), args.duration)
            lines = [json.dumps(m.to_dict(), sort_keys=True) for m in r.messages]
            lines.append(json.dumps({"run": spec, "duration_s": args.duration, **r.score.to_dict(),
                                     "events": r.events}, sort_keys=True))
            for line in lines:
                fh.write(line + "\n")
                h.update(line.encode() + b"\n")
            print(f"{spec}: {len(r.messages)} messages, SAR {r.score.sar:.2f} MAR {r.score.mar:.2f} "
                  f"(decode {r.decode_s:.1f} s)", file=sys.stderr)
    print(h.hexdigest())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
