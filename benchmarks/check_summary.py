"""Sum up ``benchmarks/check_runs.py`` JSON lines per configuration (issue 13, "Numbers").

Usage: python benchmarks/check_summary.py docs/check/runs-1413000.jsonl.gz [more.jsonl ...] [--json]

Per configuration: runs, seeds, simulated seconds, messages sent (the scorer's units: a mode-1
transmission, or one LED's message in modes 2 and 3), received (MAR), ok messages the receiver
put out (each one a message checked against the truth: ``wrong_ok``, ``phantom_ok``), wall / sim /
decode seconds per scored message, and the rate at which pulse errors reach the check: count errors
per pulse of the *timed* copies (check_runs.py docstring), with the rule-of-three 95 % upper bound
3 / n when none was seen. At that rate, the analytic undetected-error probability of one copy
(``check.undetected_probability_gl``, SPEC.md Sect. 1) of a reference mode-1 value (gyroscope x =
0.258; with the drone header 1 for paper-90-drones), per per-LED message needing 2 agreeing copies
(<= 3 P^2) and the union bound over a mode-1 transmission's R x P copies. Two-drone runs also sum
``per_drone``: transmissions, decoded (an ok message carried the content) and attributed right.
"""

from __future__ import annotations

import argparse
import gzip
import json
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def read(paths):
    for p in paths:
        opener = gzip.open if str(p).endswith(".gz") else open
        with opener(p, "rt") as f:
            for line in f:
                if line.strip():
                    yield json.loads(line)


def reference_counts(cb) -> tuple[list[int], int]:
    """Data counts (ID header included) and modulus of the reference mode-1 value's copy."""
    from npulse.protocol import check, messages

    names = messages.mode1_value(cb, "gyroscope", "x", 0.258).per_led[0]
    data = ([1] if cb.link.drone_ids is not None else []) + [cb.symbol(n).pulses for n in names]
    return data, check.rule_of(cb).modulus(data)


def summarize(rows: list[dict]) -> dict:
    from npulse.protocol import check
    from npulse.protocol.codebook import load_codebook

    by: dict[str, list[dict]] = defaultdict(list)
    for r in rows:
        by[r["config"]].append(r)
    out = {}
    for name, rs in by.items():
        sent = sum(r["messages_sent"] for r in rs)
        s = {"runs": len(rs), "seeds": sorted(r["seed"] for r in rs), "codebook": rs[0]["codebook"],
             "simulated_s": sum(r["duration_s"] for r in rs), "messages_sent": sent,
             "messages_ok": sum(r["messages_ok"] for r in rs), "ok_messages_out": sum(r["ok_messages_out"] for r in rs),
             "wrong_ok": sum(r["wrong_ok"] for r in rs), "phantom_ok": sum(r["phantom_ok"] for r in rs),
             "wall_s": round(sum(r["wall_s"] for r in rs), 1)}
        for k in ("sim_s", "decode_s"):
            if all(k in r for r in rs):
                s[k] = round(sum(r[k] for r in rs), 1)
        s["wall_s_per_message"] = round(s["wall_s"] / sent, 2) if sent else None
        n = sum(r.get("timed_pulses", 0) for r in rs)
        lost, gained = sum(r.get("timed_pulses_lost", 0) for r in rs), sum(r.get("timed_pulses_gained", 0) for r in rs)
        s.update(timed_copies=sum(r.get("timed_copies", 0) for r in rs), timed_pulses=n, timed_lost=lost, timed_gained=gained,
                 timed_undetected_copies=sum(r.get("timed_undetected_copies", 0) for r in rs),
                 pulses_seen=sum(r.get("pulses_seen", 0) for r in rs), pulses_lost=sum(r.get("pulses_lost", 0) for r in rs),
                 pulses_extra=sum(r.get("pulses_extra", 0) for r in rs))
        if n:
            el = lost / n if lost else 3.0 / n
            eg = gained / n if gained else 3.0 / n
            cb = load_codebook(ROOT / "codebooks" / f"{rs[0]['codebook']}.yaml")
            data, q = reference_counts(cb)
            p = check.undetected_probability_gl(data, q, el, eg)
            copies = cb.link.redundancy * cb.link.leds
            s["rate"] = {"loss": el, "gain": eg, "upper_bound_loss": not lost, "upper_bound_gain": not gained}
            s["analytic"] = {"reference_counts": data, "q": q, "per_copy": p, "per_message_2_agree": 3 * p * p,
                             "mode1_union": copies * p, "mode1_union_copies": copies}
        if any(r.get("per_drone") for r in rs):
            pd = defaultdict(lambda: defaultdict(int))
            for r in rs:
                for body, v in (r.get("per_drone") or {}).items():
                    for k in ("messages_sent", "messages_ok", "decoded", "attributed"):
                        pd[body][k] += v[k]
            tot = {k: sum(v[k] for v in pd.values()) for k in ("messages_sent", "messages_ok", "decoded", "attributed")}
            s["per_drone"] = {b: dict(v) for b, v in sorted(pd.items())}
            s["drones_total"] = tot
        out[name] = s
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("files", nargs="+")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    res = summarize(list(read(a.files)))
    if a.json:
        print(json.dumps(res, indent=1))
        return
    for name, s in res.items():
        print(f"{name}: {s['runs']} runs ({s['codebook']}), {s['simulated_s']} s simulated, "
              f"{s['messages_sent']} messages sent, {s['messages_ok']} received, {s['ok_messages_out']} ok out, "
              f"wrong_ok {s['wrong_ok']}, phantom_ok {s['phantom_ok']}; wall {s['wall_s']} s "
              f"({s['wall_s_per_message']} s per message"
              + (f", sim {s['sim_s']} s, decode {s['decode_s']} s" if "sim_s" in s else "") + ")")
        if "rate" in s:
            r, an = s["rate"], s["analytic"]
            print(f"  timed: {s['timed_copies']} copies, {s['timed_pulses']} pulses, lost {s['timed_lost']}, "
                  f"gained {s['timed_gained']} (rate {'<=' if r['upper_bound_loss'] else ''}{r['loss']:.2g} lost, "
                  f"{'<=' if r['upper_bound_gain'] else ''}{r['gain']:.2g} gained), undetected copies "
                  f"{s['timed_undetected_copies']}; P_u per copy {an['per_copy']:.2g} (q {an['q']}), per message "
                  f"{an['per_message_2_agree']:.2g}, mode-1 union {an['mode1_union']:.2g}")
        if "drones_total" in s:
            t = s["drones_total"]
            print(f"  drones: {t['messages_sent']} transmissions, {t['messages_ok']} received, {t['decoded']} decoded, "
                  f"{t['attributed']} attributed right; per drone {s['per_drone']}")


if __name__ == "__main__":
    main()
