"""Edge-level error channel fitted to the stressed runs, feeding the reference decoder (issue 13, "Numbers").

Usage: python benchmarks/check_channel.py runs.jsonl --messages 100000 --seed 1313 --jobs 2 [--json]

This is a *channel model*, not a simulation: it draws messages, builds their exact edges with the
protocol timeline (``codebooks/paper-90-checked.yaml``; the dark lab at t_p = 500 µs as in
``benchmarks/check_runs.py``), perturbs the edges with what ``check_runs.py`` measured for that
configuration, and decodes them with ``npulse.protocol.decoder.decode_edges`` (bounded gaps on):

- each transmitted copy draws one measured copy (from the runs of that configuration) and takes
  its loss fraction as every pulse's loss probability and its extra pulses per pulse as its rate
  (losses come in bursts: a per-pulse iid rate would destroy every copy at 60 m); runs without
  per-copy data fall back to the pooled per-pulse rates;
- the rising and falling edge of each kept pulse move by residuals drawn from the measured ones
  (for a copy that drew a whole-received copy: from those within the jitter band 2J);
- extra pulses, Poisson with that rate, each at a transmitted pulse's
  rise plus a measured extra-pulse offset, with a measured ON time (overlapping pulses merge);
- one noise-only stream per transmission (extra pulses alone, same rate over the same span): what
  it decodes ok is ``phantom_ok``.

The receiver's rules after the decoder are applied as ``host/receiver`` does: a per-LED message is
ok with >= ``min_agree`` (2) agreeing copies; in mode 1 the ok per-LED messages of >= 2 LEDs are
voted across LEDs (``vote_across_leds``). ``wrong_ok``: an ok message whose symbols differ from what
that LED sent (or, voted, from the broadcast). It also prints the analytic undetected-error
probability (``check.undetected_probability_gl``) at the rates the runs measured.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

MIN_AGREE = 2
POOL = 100  # distinct messages per chunk of 500 transmissions (timelines are costly to build)


def fit(path: str) -> dict:
    """Per configuration: pooled rates and residual samples from the runs' JSON lines."""
    import gzip

    out: dict[str, dict] = {}
    for line in (gzip.open(path, "rt") if path.endswith(".gz") else open(path)):
        r = json.loads(line)
        c = out.setdefault(r["config"], {"runs": 0, "seeds": [], "seen": 0, "lost": 0, "extra": 0, "rise": [], "fall": [],
                                          "off": [], "on": [], "timed_copies": 0, "timed_pulses": 0,
                                          "timed_lost": 0, "timed_gained": 0, "timed_structure": 0,
                                          "timed_undetected": 0, "messages_sent": 0, "wrong_ok": 0,
                                          "phantom_ok": 0, "messages_ok": 0, "copies_sent": 0, "copies_missed": 0,
                                          "copy_rows": []})
        c["copy_rows"] += [row for row in r.get("copy_rows", []) if row[0] > 0]
        c["runs"] += 1
        c["seeds"].append(r["seed"])
        c["seen"] += r["pulses_seen"]
        c["lost"] += r["pulses_lost"]
        c["extra"] += r["pulses_extra"]
        c["rise"] += r["rise_residual_us"]
        c["fall"] += r["fall_residual_us"]
        n = min(len(r["extra_offset_us"]), len(r["extra_on_us"]))
        c["off"] += r["extra_offset_us"][:n]
        c["on"] += r["extra_on_us"][:n]
        for k, j in (("timed_copies", "timed_copies"), ("timed_pulses", "timed_pulses"), ("timed_lost", "timed_pulses_lost"),
                     ("timed_gained", "timed_pulses_gained"), ("timed_structure", "timed_structure_errors"),
                     ("timed_undetected", "timed_undetected_copies")):
            c[k] += r.get(j, 0)
        for k in ("messages_sent", "wrong_ok", "phantom_ok", "messages_ok", "copies_sent", "copies_missed"):
            c[k] += r[k]
    for c in out.values():
        sent = c["seen"] + c["lost"]
        c["eps_loss"] = c["lost"] / sent if sent else 0.0
        c["extra_rate"] = c["extra"] / sent if sent else 0.0
    return out


def _message(cfg: str, cb, rng):
    from npulse.protocol import messages

    pre = [s.text for s in cb.symbols if s.kind == "message"]
    offline = rng.random() < 0.25
    if cfg.endswith("mode3"):
        return messages.offline(cb, [pre[rng.integers(len(pre))]]) if offline else messages.mode3_ids(cb)
    if cfg.endswith("mode2"):
        if offline:
            return messages.offline(cb, [pre[i] for i in rng.choice(len(pre), 4, replace=False)], mode=2)
        v = [float(rng.uniform(1, 9.99) * 10.0 ** rng.integers(-4, 4) * rng.choice([-1, 1])) for _ in range(3)]
        return messages.mode2_values(cb, int(rng.integers(1, 7)), v)
    if offline:
        return messages.offline(cb, [pre[rng.integers(len(pre))]])
    v = float(rng.uniform(1, 9.99) * 10.0 ** rng.integers(-4, 4) * rng.choice([-1, 1]))
    return messages.mode1_value(cb, int(rng.integers(1, 7)), "xyz"[int(rng.integers(3))], v)


def _rates(r: np.ndarray, bounds: list[tuple[int, int]], p: dict, rng) -> tuple[np.ndarray, float]:
    """Per-pulse loss probabilities and the expected extra pulses: each copy draws one measured
    copy's (lost / pulses, extra / pulses) jointly (losses and extras come in bursts, not iid);
    without per-copy data, the pooled rates."""
    rows = p.get("copy_rows")
    if rows is None or not len(rows):
        return np.full(r.size, p["eps_loss"]), p["extra_rate"] * r.size, np.zeros(r.size, dtype=bool)
    loss = np.zeros(r.size)
    clean = np.zeros(r.size, dtype=bool)
    extra = 0.0
    for a, b in bounds:
        m = (r >= a) & (r < b)
        n, lost, ex = rows[rng.integers(len(rows))]
        loss[m] = lost / n
        clean[m] = lost == 0 and ex == 0
        extra += ex / n * int(m.sum())
    return loss, extra, clean


def _perturb(e: np.ndarray, p: dict, rng, noise_only: bool = False,
             bounds: list[tuple[int, int]] | None = None) -> np.ndarray:
    r, f = e[0::2].astype(np.int64), e[1::2].astype(np.int64)
    loss, n_extra, clean = _rates(r, bounds or [(int(r[0]), int(r[-1]) + 1)], p, rng)
    iv = []
    if not noise_only:
        keep = rng.random(r.size) >= loss
        # a copy the runs saw whole takes the residuals within the jitter band (the pulses of its own
        # track); the others take all measured residuals (tracks beside the LED included)
        cl = clean[keep]
        rr, ff = r[keep].copy(), f[keep].copy()
        for mask, ra, fa in ((cl, p["rise_in"], p["fall_in"]), (~cl, p["rise"], p["fall"])):
            if mask.any() and ra.size and fa.size:
                rr[mask] += rng.choice(ra, int(mask.sum()))
                ff[mask] += rng.choice(fa, int(mask.sum()))
        iv.append(np.column_stack((rr, ff)))
    k = rng.poisson(n_extra)
    if k and p["off"].size:
        j = rng.integers(p["off"].size, size=k)
        base = r[rng.integers(r.size, size=k)] + p["off"][j]
        iv.append(np.column_stack((base, base + p["on"][j])))
    if not iv:
        return np.zeros(0, np.int64)
    a = np.concatenate(iv)
    a = a[a[:, 1] > a[:, 0]]
    if not a.size:
        return np.zeros(0, np.int64)
    a = a[np.argsort(a[:, 0], kind="stable")]
    reach = np.maximum.accumulate(a[:, 1])  # overlapping (or touching) pulses merge into one
    new = np.concatenate(([True], a[1:, 0] > reach[:-1] + 1))
    starts = a[new, 0]
    group = np.cumsum(new) - 1
    ends = np.maximum.reduceat(a[:, 1], np.flatnonzero(new))
    assert ends.size == starts.size == group[-1] + 1
    return np.column_stack((starts, ends)).ravel()


def run_chunk(job) -> dict:
    cfg, n_tx, seed, params = job
    import check_runs
    from npulse.protocol.decoder import decode_edges, vote_across_leds
    from npulse.protocol.timeline import build_timeline

    _, cb, _, _ = check_runs.configs()[cfg]
    if params.get("unchecked"):  # control: the same channel on the paper's framing (no check symbol)
        cb = replace(cb, link=replace(cb.link, check_modulus=None, check_modulus_digit=None))
    p = {k: np.asarray(v, dtype=np.int64) for k, v in params.items() if k in ("rise", "fall", "off", "on")}
    p.update({k: params[k] for k in ("eps_loss", "extra_rate")})
    j2 = 2 * cb.link.jitter_us
    p["rise_in"] = p["rise"][np.abs(p["rise"]) <= j2]
    p["fall_in"] = p["fall"][np.abs(p["fall"]) <= j2]
    if params.get("copy_rows"):
        p["copy_rows"] = np.asarray(params["copy_rows"], dtype=float)
    rng = np.random.default_rng(seed)
    res = {"config": cfg, "seed": seed, "transmissions": 0, "messages": 0, "ok": 0, "wrong_ok": 0, "phantom_ok": 0,
           "voted_ok": 0, "voted_wrong_ok": 0, "lies": []}
    pool: list = []  # a pool of POOL drawn messages per chunk, their timelines built once
    for _ in range(n_tx):
        if len(pool) < POOL:
            tr = _message(cfg, cb, rng)
            pool.append((tr, build_timeline(cb, [tr])))
        tr, tl = pool[int(rng.integers(len(pool)))]
        res["transmissions"] += 1
        per_led_ok = []
        for led, names in enumerate(tr.per_led):
            if not names:
                continue
            res["messages"] += 1
            bounds = [(c.start_us, c.end_us) for c in tl.copies if c.led == led]
            e = _perturb(tl.edges[led], p, rng, bounds=bounds)
            if not e.size:
                continue
            # single-copy acceptance asked for: this benchmark applies MIN_AGREE itself, and the vote across
            # LEDs below takes single copies (it needs 2 agreeing copies over its LEDs: SPEC.md Sect. 5)
            d = decode_edges(cb, [e], start_us=int(e[0]) - 10**6, end_us=int(e[-1]) + 10**6, min_agree=1)
            for m in d.messages:
                if m.status != "ok":
                    continue
                m = replace(m, leds=(led,))  # decoded alone: the decoder called it LED 0
                per_led_ok.append(m)
                if m.agree >= MIN_AGREE:
                    res["ok"] += 1
                    if m.symbols != tuple(names):
                        res["wrong_ok"] += 1
                        res["lies"].append({"sent": list(names), "got": list(m.symbols), "seed": seed})
        if tr.mode == 1 and len({m.leds for m in per_led_ok}) >= 2:
            for v in vote_across_leds(cb, per_led_ok):
                if v.status == "ok" and len(v.leds) >= 2:
                    res["voted_ok"] += 1
                    if v.symbols != tuple(tr.per_led[0]):
                        res["voted_wrong_ok"] += 1
                        res["lies"].append({"sent": list(tr.per_led[0]), "got": list(v.symbols), "voted": True,
                                            "seed": seed})
        ref = next(e for e in tl.edges if e.size)
        noise = _perturb(ref, p, rng, noise_only=True,
                         bounds=[(c.start_us, c.end_us) for c in tl.copies if c.led == tl.copies[0].led])
        if noise.size:
            d = decode_edges(cb, [noise], start_us=int(noise[0]) - 10**6, end_us=int(noise[-1]) + 10**6, min_agree=1)
            res["phantom_ok"] += sum(1 for m in d.messages if m.status == "ok" and m.agree >= MIN_AGREE)
    return res


def analytic(fitted: dict) -> dict:
    """P_undetected per copy at the measured rates (raw edge-level and timed residual), with bounds."""
    from npulse.protocol import check
    from npulse.protocol.codebook import load_codebook

    from check_runs import ROOT

    cb = load_codebook(ROOT / "codebooks" / "paper-90-checked.yaml")
    rule = check.rule_of(cb)
    examples = {"mode-1 value 0.258": [6, 6, 9, 7, 10, 13, 6], "LED_4": [4], "LOW_BATTERY": [15]}
    out = {}
    for cfg, c in fitted.items():
        tp = c["timed_pulses"]
        el = c["timed_lost"] / tp if tp else None
        eg = c["timed_gained"] / tp if tp else None
        upper = 3.0 / tp if tp else None  # 95 % upper bound on a rate with 0 events seen
        row = {"raw_eps_loss": c["eps_loss"], "raw_extra_rate": c["extra_rate"], "timed_pulses": tp,
               "timed_copies": c["timed_copies"], "timed_eps_loss": el, "timed_eps_gain": eg,
               "timed_eps_upper95_if_zero": upper, "p_undetected_per_copy": {}}
        for name, data in examples.items():
            q = rule.modulus(data)
            r = {"q": q, "at_raw": check.undetected_probability_gl(data, q, min(c["eps_loss"], 0.99),
                                                                    min(c["extra_rate"], 0.99))}
            if tp:
                le = el if (el or eg) else upper
                ge = eg if (el or eg) else upper
                r["at_timed"] = check.undetected_probability_gl(data, q, le, ge)
                r["at_timed_per_message_min_agree2"] = 3 * r["at_timed"] ** 2
                r["at_timed_per_mode1_transmission_union"] = 12 * r["at_timed"]
            row["p_undetected_per_copy"][name] = r
        out[cfg] = row
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("runs", help="JSON lines from benchmarks/check_runs.py")
    ap.add_argument("--messages", type=int, default=100_000, help="per-LED messages in all (about)")
    ap.add_argument("--seed", type=int, default=1313)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--unchecked", action="store_true", help="control: the same channel and messages on the paper's "
                                                             "framing (paper-90 counts and timing, no check symbol)")
    a = ap.parse_args()
    fitted = fit(a.runs)
    cfgs = sorted(fitted)
    per_tx = {"dark-lab-tp500": 4, "uav-yaw360-mode1": 4, "uav-60m-mode3": 4, "uav-60m-mode2": 4}
    n_tx = max(1, a.messages // (4 * len(cfgs)))
    chunk = 500
    jobs = []
    for ci, cfg in enumerate(cfgs):
        c = fitted[cfg]
        params = {"eps_loss": c["eps_loss"], "extra_rate": c["extra_rate"], "rise": c["rise"], "fall": c["fall"],
                  "off": c["off"], "on": c["on"], "copy_rows": c["copy_rows"], "unchecked": a.unchecked}
        for k in range(0, n_tx, chunk):
            jobs.append((cfg, min(chunk, n_tx - k), a.seed * 1000 + ci * 100 + k // chunk, params))
    total: dict[str, dict] = {}
    with ProcessPoolExecutor(a.jobs) as pool:
        for r in pool.map(run_chunk, jobs):
            t = total.setdefault(r["config"], {"seeds": [], "transmissions": 0, "messages": 0, "ok": 0, "wrong_ok": 0,
                                               "phantom_ok": 0, "voted_ok": 0, "voted_wrong_ok": 0, "lies": []})
            t["seeds"].append(r["seed"])
            for k in ("transmissions", "messages", "ok", "wrong_ok", "phantom_ok", "voted_ok", "voted_wrong_ok"):
                t[k] += r[k]
            t["lies"] += r["lies"]
    an = analytic(fitted)
    report = {"seed": a.seed, "runs_file": a.runs, "unchecked_control": a.unchecked, "fitted_from_runs": {k: {x: fitted[k][x] for x in (
        "runs", "seeds", "eps_loss", "extra_rate", "seen", "lost", "extra")} for k in cfgs},
        "channel": total, "analytic": an,
        "all": {k: sum(t[k] for t in total.values()) for k in ("transmissions", "messages", "ok", "wrong_ok",
                                                               "phantom_ok", "voted_ok", "voted_wrong_ok")}}
    if a.json:
        print(json.dumps(report))
    else:
        for cfg in cfgs:
            t, f = total[cfg], fitted[cfg]
            print(f"{cfg}: fitted from {f['runs']} runs (seeds {min(f['seeds'])}..{max(f['seeds'])}): "
                  f"loss {f['eps_loss']:.4f}, extra {f['extra_rate']:.4f} per pulse; channel: "
                  f"{t['messages']} messages, {t['ok']} ok, wrong_ok {t['wrong_ok']}, phantom_ok {t['phantom_ok']}, "
                  f"voted ok {t['voted_ok']} (wrong {t['voted_wrong_ok']})")
        print("all:", report["all"])
        print(json.dumps(an, indent=1))


if __name__ == "__main__":
    main()
