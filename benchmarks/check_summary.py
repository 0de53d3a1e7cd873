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

Per message (``per_message``, SPEC.md Sect. 1 "Per message"): ``check.wrong_message_probability``
for the message kinds the configuration sends, with N the copies that are voted together: mode 1
(dark lab, yaw mode 1, two drones): a value and a predefined message on all P LEDs, N = R x P (the
vote across LEDs; it covers the per-LED messages too), with the drone header for two drones; mode 2:
a mode-2 value, the sensor digit and a predefined message, one per LED, N = R; mode 3: the LED IDs,
N = R (the confirmation by another LED only lowers it). Per kind the worst content: every LED ID,
predefined message, sensor code and drone ID is evaluated; values (10^5-10^7 of them) by a search
(the reference value 0.258, 60 seeded random ones, then coordinate ascent on S_2 over every digit
position), so the value's maximum is the largest one found, not a proven maximum. Rates: the timed
count errors per pulse, the 95 % upper bound (Clopper-Pearson, 1 - 0.05^(1/n) for a count of 0)
where a count is 0 (``at_rate``); ``at_upper``: the largest value over the rates' 95 % box
(``per_message``).

Correlation (``same_wrong``): among the runs' ``timed_undetected_detail`` (the timed copies that
passed the check with wrong counts), pairs of copies of one message (same run, same sent counts,
starts less than one transmission's span apart, R (copy + G); in mode 1 across LEDs too) and how many of those carried the
same received counts (the event the bound squares), against the pairs expected if copies failed
independently at the observed per-copy rate.
"""

from __future__ import annotations

import argparse
import gzip
import json
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))  # check_foreign, check_runs


# the fields every run line of check_runs.py carries and the summary reads
REQUIRED = ("config", "seed", "codebook", "duration_s", "messages_sent", "messages_ok", "ok_messages_out",
            "wrong_ok", "phantom_ok", "wall_s")


def read(paths):
    """The run records of ``check_runs.py`` files (JSON lines, ``.gz`` read as gzip); a line that is not
    JSON, not an object, or lacks one of ``REQUIRED`` is a ``ValueError`` naming ``file:line``."""
    for p in paths:
        opener = gzip.open if str(p).endswith(".gz") else open
        with opener(p, "rt") as f:
            for no, line in enumerate(f, 1):
                if line.strip():
                    try:
                        row = json.loads(line)
                    except json.JSONDecodeError as exc:
                        raise ValueError(f"{p}:{no}: not a JSON line ({exc.msg})") from None
                    if not isinstance(row, dict):
                        raise ValueError(f"{p}:{no}: not a run record (a JSON object)")
                    missing = [k for k in REQUIRED if k not in row]
                    if missing:
                        raise ValueError(f"{p}:{no}: run record without {', '.join(missing)}")
                    yield row


def reference_counts(cb) -> tuple[list[int], int]:
    """Data counts (ID header included) and modulus of the reference mode-1 value's copy."""
    from npulse.protocol import check, messages

    names = messages.mode1_value(cb, "gyroscope", "x", 0.258).per_led[0]
    data = ([1] if cb.link.drone_ids is not None else []) + [cb.symbol(n).pulses for n in names]
    return data, check.rule_of(cb).modulus(data)


def mode_of(name: str, rows: list[dict]) -> int:
    """The configuration's mode: the runs' ``mode`` field (dense runs), else from its name."""
    if rows and rows[0].get("mode"):
        return int(rows[0]["mode"])
    return 3 if name.endswith("mode3") else 2 if name.endswith("mode2") else 1


def upper95(k: int, n: int) -> float:
    """One-sided 95 % upper bound on a binomial rate k / n (Clopper-Pearson; 1 - 0.05^(1/n) at k = 0)."""
    from scipy.special import betaincinv  # the beta quantile (scipy.stats takes seconds to import)

    return 1.0 - 0.05 ** (1.0 / n) if k == 0 else float(betaincinv(k + 1, n - k, 0.95))


def _positions(cb, kind: str) -> list[list[int]]:
    """Allowed data counts per position of a value (header first with drone IDs)."""
    digit = lambda d: cb.digit(d).pulses  # noqa: E731
    head = [list(range(1, cb.link.drone_ids + 1))] if cb.link.drone_ids is not None else []
    sensors = [digit(x.code) for x in cb.sensors]
    axes = [digit(code) for code, _ in cb.axes]
    body = [axes] + [[digit(d) for d in range(10)] for _ in range(5)]
    return head + ([sensors] if kind == "value1" else []) + body


def worst_value(cb, kind: str, el: float, eg: float, seed: int = 13) -> tuple[list[int], list[int]]:
    """(reference counts, counts with the largest S_2 found) of a ``kind`` value (module doc)."""
    import numpy as np

    from npulse.protocol import check, messages

    rule = check.rule_of(cb)
    head = [1] if cb.link.drone_ids is not None else []
    if kind == "value1":
        names = messages.mode1_value(cb, "gyroscope", "x", 0.258).per_led[0]
    else:
        names = messages.mode2_values(cb, "gyroscope", (0.258, 0.0, 0.0)).per_led[0]
    ref = head + [cb.symbol(x).pulses for x in names]
    pos = _positions(cb, kind)
    s2 = lambda c: check.undetected_power_sum(c, rule, el, eg, 2)  # noqa: E731
    rng = np.random.default_rng([seed, len(pos)])
    starts = [ref] + [[int(rng.choice(p)) for p in pos] for _ in range(60)]
    best = max(starts, key=s2)
    val = s2(best)
    for _ in range(2):
        for i, p in enumerate(pos):
            for c in p:
                cand = best[:i] + [c] + best[i + 1:]
                v = s2(cand)
                if v > val:
                    best, val = cand, v
    return ref, best


def per_message(cb, mode: int, lost: int, gained: int, n: int) -> dict:
    """Per message kind of ``mode``: the worst content's ``wrong_message_probability``, N copies
    voted together (module doc), at the measured rates (``at_rate``: k / n, or the 95 % upper bound
    where k = 0) and over the rates' 95 % box (``at_upper``: the largest value on a 5 x 5 grid from 0
    to each rate's 95 % upper bound, the measured point included, for the three worst contents at
    the measured rate; the probability is not monotone in the rates: once errors spread over many
    patterns it falls again, so the upper bounds themselves need not give the largest value)."""
    import numpy as np

    from npulse.protocol import check

    rule = check.rule_of(cb)
    R, P = cb.link.redundancy, cb.link.leds
    el0 = lost / n if lost else upper95(0, n)
    eg0 = gained / n if gained else upper95(0, n)
    ul, ug = upper95(lost, n), upper95(gained, n)
    grid = [(a, b) for a in sorted({el0, *np.linspace(0, ul, 5)}) for b in sorted({eg0, *np.linspace(0, ug, 5)})]
    heads = [[d] for d in range(1, cb.link.drone_ids + 1)] if cb.link.drone_ids is not None else [[]]
    kinds = {1: [("value1", R * P), ("predefined", R * P)], 2: [("value2", R), ("sensor", R), ("predefined", R)],
             3: [("led_id", R)]}[mode]
    out = {"mode": mode, "rates": {"at_rate": {"loss": el0, "gain": eg0}, "upper95": {"loss": ul, "gain": ug}},
           "kinds": {}}
    for kind, copies in kinds:
        row: dict = {"copies": copies}
        if kind in ("value1", "value2"):
            ref, worst = worst_value(cb, kind, el0, eg0)
            contents = {"reference 0.258": ref, "worst found": worst}
        else:
            base = {"led_id": [[s.pulses] for s in cb.symbols if s.kind == "led_id"],
                    "predefined": [[s.pulses] for s in cb.symbols if s.kind == "message"],
                    "sensor": [[cb.digit(x.code).pulses] for x in cb.sensors]}[kind]
            contents = {f"{h + b}": h + b for h in heads for b in base}
        probs = {k: check.wrong_message_probability(c, rule, el0, eg0, copies) for k, c in contents.items()}
        worst_key = max(probs, key=probs.get)
        row["at_rate"] = {"worst": probs[worst_key], "worst_counts": contents[worst_key],
                          "per_copy": check.undetected_power_sum(contents[worst_key], rule, el0, eg0, 1)}
        if kind in ("value1", "value2"):
            row["at_rate"].update(reference=probs["reference 0.258"], reference_counts=contents["reference 0.258"])
        top = sorted(probs, key=probs.get, reverse=True)[:3]
        box = max(((check.wrong_message_probability(contents[k], rule, a, b, copies), k, a, b)
                   for k in top for a, b in grid), key=lambda t: t[0])
        row["at_upper"] = {"worst": box[0], "worst_counts": contents[box[1]], "loss": box[2], "gain": box[3]}
        row["meets_1e-6"] = row["at_rate"]["worst"] <= 1e-6
        row["meets_1e-6_over_box"] = box[0] <= 1e-6
        out["kinds"][kind] = row
    return out


def _add_differences(out: dict, sent: list[int], got: list[int]) -> None:
    """Add a copy's pulses lost and gained, symbol by symbol (sent and received counts of one
    length), to ``out["lost"]`` and ``out["gained"]``."""
    diff = [g - x for g, x in zip(got, sent)]
    out["lost"] += -sum(v for v in diff if v < 0)
    out["gained"] += sum(v for v in diff if v > 0)


def cross_copies(cb, mode: int, rows: list[dict], eps_loss: float = 0.0, eps_gain: float = 0.0,
                 timed_copies: int = 0) -> dict:
    """Undetected timed copies that the per-pulse model does not explain, with their pulses and count
    differences, so the rates can be taken without them: ``another_source``, another source's correct
    copy (mode 3: another LED's ID copy, LED_k and its check, with the same header; drone IDs: the
    same data and check under another drone's header), and ``implausible``, any other whose error
    vector the model at the measured rates (``eps_loss``, ``eps_gain``) expects less than 1e-3 times
    in ``timed_copies`` copies (P(e) = prod_i P(D_i = e_i), ``check._symbol_errors``), such as a
    valid copy of a different predefined message (at 60 m in mode 2 the LEDs are 10-15 px apart and
    the benchmark's nearest-LED matching cannot tell whose copy a track carried)."""
    from npulse.protocol import check

    rule = check.rule_of(cb)
    out = {"copies": 0, "another_source": 0, "implausible": 0, "pulses": 0, "lost": 0, "gained": 0, "rows": []}
    D = cb.link.drone_ids
    for r in rows:
        for d in r.get("timed_undetected_detail") or []:
            sent, got = list(d["sent"]), list(d["counts"])
            if len(got) != len(sent):
                continue
            head = sent[:1] if D is not None else []
            others = []
            if mode == 3:
                others += [head + [k] for k in range(1, cb.link.leds + 1) if head + [k] != sent[:-1]]
            if D is not None:
                others += [[h] + sent[1:-1] for h in range(1, D + 1) if h != sent[0]]
            diff = [g - x for g, x in zip(got, sent)]
            if any(got == o + [rule.check_count(o)] for o in others):
                out["another_source"] += 1
            else:
                p = 1.0
                for x, e in zip(sent, diff):
                    p *= check._symbol_errors(x, eps_loss, eps_gain).get(e, 0.0)
                if p * timed_copies >= 1e-3:
                    continue
                out["implausible"] += 1
            out["copies"] += 1
            out["pulses"] += sum(sent)
            _add_differences(out, sent, got)
            out["rows"].append(d)
    return out


def same_wrong(cb, rows: list[dict], mode: int, timed_copies: int, undetected: int, cross: list[dict] = ()) -> dict:
    """Pairs of undetected wrong copies of one message in the runs, and how many carried the same
    received counts (module doc); ``expected_pairs``: if copies failed independently at the
    observed per-copy rate; ``pairs_same_counts_not_cross``: those where neither copy is another
    source's correct copy (``cross_copies``)."""
    pairs = same = same_count_errors = 0
    crossed = {id(d) for d in cross}
    have = sum(1 for r in rows if "timed_undetected_detail" in r)
    for r in rows:
        det = r.get("timed_undetected_detail") or []
        t_p = int(r.get("t_p_us") or cb.link.t_p)
        L = cb.link
        for i, a in enumerate(det):
            # one transmission: R copies of (pulses t_p + a symbol gap per symbol) and the copy gaps
            span = L.redundancy * (sum(a["sent"]) * t_p + len(a["sent"]) * L.symbol_off_periods * t_p
                                   + L.message_gap_periods * t_p)
            for b in det[i + 1:]:
                if a["sent"] != b["sent"] or abs(a["start_us"] - b["start_us"]) >= span:
                    continue
                if mode != 1 and a["led"] != b["led"]:
                    continue
                pairs += 1
                same += a["counts"] == b["counts"]
                same_count_errors += a["counts"] == b["counts"] and id(a) not in crossed and id(b) not in crossed
    group = 3 * 4 if mode == 1 else 3
    p = undetected / timed_copies if timed_copies else 0.0
    return {"runs_with_detail": have, "undetected_copies": undetected, "pairs_in_one_message": pairs,
            "pairs_same_counts": same, "pairs_same_counts_not_cross": same_count_errors, "copies_per_message": group,
            "expected_pairs_if_independent": timed_copies * (group - 1) / 2 * p * p}


def foreign_errors(rows: list[dict]) -> dict:
    """The undetected timed copies that ``check_foreign.foreign_copies`` finds another LED sent at
    that time (the run's schedule rebuilt from its configuration and seed; no events simulated), with
    their pulses and count differences (every symbol, the check included, as the timed totals count
    them), so the rates can be taken without them: such a copy is the benchmark's matching of a track
    that moved to a neighbouring LED, no pulse error. Unlike ``cross_copies`` nothing is excluded for
    being unlikely under the model: a copy counts as foreign only where the schedule shows it."""
    import check_foreign

    out = {"undetected": 0, "foreign": 0, "pulses": 0, "lost": 0, "gained": 0}
    for r in rows:
        for c in check_foreign.foreign_copies(r):
            out["undetected"] += 1
            if not c["foreign"]:
                continue
            out["foreign"] += 1
            out["pulses"] += sum(c["sent"])
            if len(c["counts"]) == len(c["sent"]):
                _add_differences(out, c["sent"], c["counts"])
    return out


def summarize(rows: list[dict], foreign: bool = False) -> dict:
    """Per configuration (module doc); with ``foreign`` also the per-message bound without the copies
    that the schedule shows to be another LED's (``foreign_errors``; about 1 s per run with detail)."""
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
        structure = sum(r.get("timed_structure_errors", 0) for r in rs)
        s["timed_structure_errors"] = structure
        s["timed_structure_rate"] = structure / s["timed_copies"] if s["timed_copies"] else None
        if n:
            cbk = load_codebook(ROOT / "codebooks" / f"{rs[0]['codebook']}.yaml")
            s["per_message"] = per_message(cbk, mode_of(name, rs), lost, gained, n)
            rate = s["per_message"]["rates"]["at_rate"]
            x = cross_copies(cbk, mode_of(name, rs), rs, rate["loss"], rate["gain"], s["timed_copies"])
            s["same_wrong"] = same_wrong(cbk, rs, mode_of(name, rs), s["timed_copies"], s["timed_undetected_copies"],
                                         x["rows"])
            s["cross_copies"] = {k: v for k, v in x.items() if k != "rows"}
            if x["copies"]:  # the count errors alone: another source's whole copy is no pulse error
                s["per_message_count_errors_only"] = per_message(cbk, mode_of(name, rs), lost - x["lost"],
                                                                 gained - x["gained"], n - x["pulses"])
            if foreign:
                f = foreign_errors(rs)
                s["foreign_copies"] = f
                s["per_message_without_foreign"] = per_message(cbk, mode_of(name, rs), lost - f["lost"],
                                                               gained - f["gained"], n - f["pulses"])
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


def _without_foreign(s: dict, kind: str, first: bool) -> str:
    if "per_message_without_foreign" not in s:
        return ""
    row, f = s["per_message_without_foreign"]["kinds"][kind], s["foreign_copies"]
    verdict = "yes" if row["meets_1e-6"] else "**no**"
    return f"{row['at_rate']['worst']:.2g} ({verdict})" + (f" ({f['foreign']} / {f['undetected']})" if first else "")


def markdown(res: dict) -> str:
    """One row per configuration and message kind: the per-message bound and the correlation counts."""
    out = ["| configuration | runs | timed pulses (lost / gained) | kind (N copies) | per message at the rate "
           "| over the 95 % box | <= 1e-6 | count errors only | undetected copies (another source's / implausible) "
           "| same-content pairs (expected if independent) |", "|---" * 10 + "|"]
    verified = any("foreign_copies" in s for s in res.values())
    if verified:
        out[0] += " without another LED's copies (verified / undetected) |"
        out[1] += "---|"
    for name, s in res.items():
        if "per_message" not in s:
            continue
        pm, sw, xc = s["per_message"], s["same_wrong"], s.get("cross_copies", {})
        only = s.get("per_message_count_errors_only", {}).get("kinds", {})
        for i, (kind, row) in enumerate(pm["kinds"].items()):
            first = i == 0
            o = only.get(kind)
            out.append("| " + " | ".join([
                name if first else "", str(s["runs"]) if first else "",
                f"{s['timed_pulses']:,} ({s['timed_lost']} / {s['timed_gained']})" if first else "",
                f"{kind} ({row['copies']})", f"{row['at_rate']['worst']:.2g}", f"{row['at_upper']['worst']:.2g}",
                ("yes" if row["meets_1e-6"] else "**no**") + ("" if row["meets_1e-6_over_box"] else " (box: no)"),
                f"{o['at_rate']['worst']:.2g}" if o else "",
                (f"{s['timed_undetected_copies']} ({xc.get('another_source', 0)} / {xc.get('implausible', 0)})"
                 if sw["runs_with_detail"] else f"{s['timed_undetected_copies']} (no detail)") if first else "",
                f"{sw['pairs_same_counts']} of {sw['pairs_in_one_message']} ({sw['expected_pairs_if_independent']:.2g})"
                if first and sw["runs_with_detail"] else ("n/a" if first else "")]
                + ([_without_foreign(s, kind, first)] if verified else [])) + " |")
    return "\n".join(out)


def _print_kinds(pm: dict) -> None:
    """The worst content per kind of a ``per_message`` result, one line each."""
    for kind, row in pm["kinds"].items():
        a = row["at_rate"]
        print(f"    {kind} (N = {row['copies']}): worst {a['worst']:.2g} {a['worst_counts']}; "
              f"<= 1e-6: {'yes' if row['meets_1e-6'] else 'NO'}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("files", nargs="+")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--markdown", action="store_true",
                    help="the per-message table (issue 13: docs/results/integrity.md, 'Per message: the bound "
                         "that agreement gives')")
    ap.add_argument("--foreign", action="store_true",
                    help="also the bound without the copies the run's schedule shows another LED sent (check_foreign)")
    a = ap.parse_args()
    try:
        rows = list(read(a.files))
    except (OSError, ValueError) as exc:
        ap.error(str(exc))
    res = summarize(rows, foreign=a.foreign)
    if a.json:
        print(json.dumps(res, indent=1))
        return
    if a.markdown:
        print(markdown(res))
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
        if "per_message" in s:
            pm = s["per_message"]
            ra, ru = pm["rates"]["at_rate"], pm["rates"]["upper95"]
            print(f"  per message (mode {pm['mode']}; rates {ra['loss']:.2g} lost, {ra['gain']:.2g} gained; 95 % upper "
                  f"{ru['loss']:.2g}, {ru['gain']:.2g}); structure errors {s['timed_structure_errors']} of "
                  f"{s['timed_copies']} timed copies:")
            for kind, row in pm["kinds"].items():
                a, u = row["at_rate"], row["at_upper"]
                ref = f", reference 0.258 {a['reference']:.2g}" if "reference" in a else ""
                print(f"    {kind} (N = {row['copies']} copies): worst {a['worst']:.2g} {a['worst_counts']}{ref}; "
                      f"over the rates' 95 % box {u['worst']:.2g}; <= 1e-6: {'yes' if row['meets_1e-6'] else 'NO'} "
                      f"(over the box: {'yes' if row['meets_1e-6_over_box'] else 'NO'})")
            if "per_message_count_errors_only" in s:
                xc = s["cross_copies"]
                print(f"  of the undetected copies {xc['another_source']} are another LED's or drone's correct copy and "
                      f"{xc['implausible']} others are implausible under the model ({xc['lost']} lost, {xc['gained']} "
                      f"gained of the timed totals); without them:")
                _print_kinds(s["per_message_count_errors_only"])
            if "per_message_without_foreign" in s:
                f = s["foreign_copies"]
                print(f"  {f['foreign']} of the {f['undetected']} undetected copies another LED sent at that time (the "
                      f"schedule; {f['lost']} lost, {f['gained']} gained of the timed totals); without them:")
                _print_kinds(s["per_message_without_foreign"])
            sw = s["same_wrong"]
            print(f"  same wrong content: {sw['pairs_in_one_message']} pairs of undetected copies in one message "
                  f"({sw['pairs_same_counts']} with the same counts, {sw['pairs_same_counts_not_cross']} of them not another "
                  f"source's copy; {sw['expected_pairs_if_independent']:.2g} pairs "
                  f"expected if independent; detail in {sw['runs_with_detail']} of {s['runs']} runs)")
        if "drones_total" in s:
            t = s["drones_total"]
            print(f"  drones: {t['messages_sent']} transmissions, {t['messages_ok']} received, {t['decoded']} decoded, "
                  f"{t['attributed']} attributed right; per drone {s['per_drone']}")


if __name__ == "__main__":
    main()
