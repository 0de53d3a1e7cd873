"""Monte-Carlo check of the per-message undetected-error formula (issue 13; SPEC.md Sect. 1, "Per message").

Usage: python benchmarks/check_bound.py [--trials 200000] [--seed 13] [--json]

For each case (a message, its codebook, how many copies are voted, pulse error rates inflated so
that wrong ok messages are frequent enough to count) ``trials`` transmissions are drawn from the
independent per-pulse model of ``check.undetected_power_sum``: every pulse of every copy (header,
data and check symbols) is lost with probability eps_loss and brings an extra pulse with
probability eps_gain, independently; a copy in which a symbol keeps no pulse is a structure error
(not a count error, never passes). Two events are counted per transmission:

- ``pairs``: the rules the formula models, applied with the decoder's own code: some wrong
  received count vector occurs in >= 2 copies that pass ``CheckRule.verify``. Compared two-sided
  with ``check.wrong_message_probability`` (exact for 3 copies; for 12 copies it also counts the
  negligible case of two different wrong contents with two copies each twice): the formula must
  lie in the Clopper-Pearson interval (confidence ``--confidence``) of the count.
- ``decoder``: the copies as dynamic-timing edges (each copy's received counts, every interval on
  its nominal value: the count errors that the timing bands cannot see), decoded by the reference
  decoder ``decode_edges`` and voted as the receiver does (one LED: ``min_agree`` 2; mode 1: per-LED
  decode with ``min_agree=1``, a per-LED message ok with >= 2 agreeing copies, and
  ``vote_across_leds`` with ``min_agree`` 2 over the LEDs' ok messages); a wrong ok message is one
  whose drone or data symbols differ from what was sent. It also applies the interpretation of the
  symbols (kinds, sensor and axis tables, Float5), so it may only be lower: its interval's lower
  end must not exceed the formula. Decoded are every transmission with a wrong pair and seeded
  samples of the others: ``--single`` with >= 2 wrong copies that pass but differ, ``--single``
  with exactly one (a decoder that took one copy as a message would show there) and ``--control``
  with none; a wrong ok in a transmission without a wrong pair fails the check.

Seeds: case i draws from ``numpy.random.default_rng([seed, i])``; the seed is in the output.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Case:
    name: str
    codebook: str  # codebooks/<name>.yaml
    symbols: tuple[str, ...]  # the message's data symbols
    drone: int | None  # header, for a codebook with drone IDs
    leds: int  # LEDs sending these counts (1: a per-LED message; P: the mode-1 vote)
    eps_loss: float
    eps_gain: float


CASES = (
    Case("LED_2, one LED", "paper-90-checked", ("LED_2",), None, 1, 0.2, 0.2),
    Case("predefined 40 pulses, one LED", "paper-90-checked", ("COMPASS_ERROR",), None, 1, 0.2, 0.2),
    Case("sensor digit 1, one LED", "paper-90-checked", ("1",), None, 1, 0.2, 0.2),
    Case("mode-2 value, one LED", "paper-90-checked", ("1", "4", "2", "5", "8", "1"), None, 1, 0.05, 0.0),
    Case("mode-1 value, one LED", "paper-90-checked", ("1", "1", "4", "2", "5", "8", "1"), None, 1, 0.05, 0.0),
    Case("mode-1 value, vote over 4 LEDs", "paper-90-checked", ("1", "1", "4", "2", "5", "8", "1"), None, 4, 0.05, 0.0),
    Case("LED_3, drone 2 header, one LED", "paper-90-drones", ("LED_3",), 2, 1, 0.1, 0.1),
    Case("predefined 40, vote over 4 LEDs", "paper-90-checked", ("COMPASS_ERROR",), None, 4, 0.1, 0.1),
)


def load(name: str):
    from npulse.protocol.codebook import load_codebook

    return load_codebook(ROOT / "codebooks" / f"{name}.yaml")


def sent_counts(cb, case: Case) -> list[int]:
    """Header, data and check counts of one copy of ``case``'s message."""
    from npulse.protocol import check

    data = ([case.drone] if case.drone is not None else []) + [cb.symbol(s).pulses for s in case.symbols]
    return data + [check.rule_of(cb).check_count(data)]


def edges_of(cb, copies: np.ndarray, start: int = 0) -> np.ndarray:
    """Dynamic-timing edges of consecutive copies with these received counts (µs), every ON, symbol
    gap and copy gap on its nominal length."""
    from npulse.protocol import timeline

    L = cb.link
    parts, s = [], start
    for counts in copies:
        for p in counts:
            parts.append(timeline.symbol_pulse_edges(s, int(p), L.t_p, L.t_on))
            s += int(p) * L.t_p + L.B
        s += L.G - L.B
    return np.concatenate(parts)


def decoder_wrong_ok(cb, copies: np.ndarray, leds: int, sent_symbols: tuple, drone) -> bool:
    """Whether the reference decoder, voting as the receiver does, reports a wrong message ok."""
    from npulse.protocol import decoder

    R = cb.link.redundancy
    per = [edges_of(cb, copies[k * R:(k + 1) * R]) for k in range(leds)]
    wrong = lambda m: tuple(m.symbols) != sent_symbols or m.drone != drone  # noqa: E731
    if leds == 1:
        res = decoder.decode_edges(cb, per, start_us=-10 ** 6)
        return any(m.status == "ok" and wrong(m) for m in res.messages)
    res = decoder.decode_edges(cb, per, start_us=-10 ** 6, min_agree=1)
    if any(m.status == "ok" and m.agree >= 2 and wrong(m) for m in res.messages):
        return True
    ok = [m for m in res.messages if m.status == "ok"]
    return any(v.status == "ok" and wrong(v) for v in decoder.vote_across_leds(cb, ok, 2)) if ok else False


def ci(k: int, n: int, confidence: float) -> tuple[float, float]:
    """Clopper-Pearson interval of a binomial proportion k / n."""
    from scipy.special import betaincinv  # the beta quantile (scipy.stats takes seconds to import)

    a = 1 - confidence
    lo = 0.0 if k == 0 else float(betaincinv(k, n - k + 1, a / 2))
    hi = 1.0 if k == n else float(betaincinv(k + 1, n - k, 1 - a / 2))
    return lo, hi


def run_case(case: Case, trials: int, seed: int, index: int, confidence: float = 0.999, single: int = 300,
             control: int = 100, decode: bool = True) -> dict:
    from npulse.protocol import check

    cb = load(case.codebook)
    rule = check.rule_of(cb)
    sent = np.asarray(sent_counts(cb, case), dtype=np.int64)
    n_copies = cb.link.redundancy * case.leds
    formula = check.wrong_message_probability(sent[:-1], rule, case.eps_loss, case.eps_gain, n_copies)
    s1 = check.undetected_power_sum(sent[:-1], rule, case.eps_loss, case.eps_gain, 1)
    rng = np.random.default_rng([seed, index])
    t0 = time.process_time()
    shape = (trials, n_copies, sent.size)
    recv = sent + rng.binomial(sent, case.eps_gain, size=shape) - rng.binomial(sent, case.eps_loss, size=shape)
    cand = np.any(recv != sent, axis=2) & np.all(recv >= 1, axis=2)  # wrong, structure kept
    rows = recv[cand]
    uniq, inv = np.unique(rows, axis=0, return_inverse=True)
    passes = np.array([rule.verify([int(x) for x in u]) is None for u in uniq], dtype=bool)
    passed = np.zeros((trials, n_copies), dtype=bool)
    ident = np.full((trials, n_copies), -1, dtype=np.int64)
    passed[cand] = passes[inv.ravel()]
    ident[cand] = inv.ravel()
    n_pass = passed.sum(axis=1)
    pair = np.zeros(trials, dtype=bool)
    for t in np.flatnonzero(n_pass >= 2):
        ids = ident[t][passed[t]]
        pair[t] = np.unique(ids).size < ids.size
    k = int(pair.sum())
    lo, hi = ci(k, trials, confidence)
    out = {"case": case.name, "codebook": case.codebook, "sent_counts": [int(x) for x in sent],
           "copies": n_copies, "eps_loss": case.eps_loss, "eps_gain": case.eps_gain, "trials": trials,
           "seed": [seed, index], "per_copy_undetected_formula": s1,
           "per_copy_undetected_observed": float(passed.sum() / (trials * n_copies)),
           "wrong_pairs": k, "wrong_pairs_rate": k / trials, "formula": formula,
           "naive_pairs_bound": n_copies * (n_copies - 1) / 2 * s1 * s1,
           "confidence": confidence, "ci": [lo, hi], "formula_in_ci": lo <= formula <= hi}
    if decode:
        sub = np.random.default_rng([seed, index, 1])
        others = [np.flatnonzero((n_pass >= 2) & ~pair), np.flatnonzero(n_pass == 1), np.flatnonzero(n_pass == 0)]
        picked = np.concatenate([np.flatnonzero(pair)] + [sub.choice(o, min(m, o.size), replace=False)
                                                          for o, m in zip(others, (single, single, control))])
        wrong = {int(t): decoder_wrong_ok(cb, recv[t], case.leds, case.symbols, case.drone) for t in picked}
        kd = sum(wrong.values())
        dlo, dhi = ci(kd, trials, confidence)
        out.update(decoded=int(picked.size), decoded_not_pair=int(picked.size - pair.sum()), decoder_wrong_ok=int(kd),
                   decoder_wrong_ok_not_pair=int(sum(w and not pair[t] for t, w in wrong.items())),
                   decoder_ci=[dlo, dhi], decoder_within_formula=dlo <= formula)
    out["cpu_s"] = round(time.process_time() - t0, 2)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=200000, help="transmissions per case")
    ap.add_argument("--seed", type=int, default=13)
    ap.add_argument("--confidence", type=float, default=0.999)
    ap.add_argument("--single", type=int, default=300, help="transmissions decoded per case with one wrong passed copy, and with several that differ")
    ap.add_argument("--control", type=int, default=100, help="transmissions with none decoded per case")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    if a.trials < 1 or not 0 < a.confidence < 1 or a.single < 0 or a.control < 0:
        ap.error("--trials must be >= 1, --confidence in (0, 1), --single and --control >= 0")
    res = [run_case(c, a.trials, a.seed, i, a.confidence, a.single, a.control) for i, c in enumerate(CASES)]
    ok = all(r["formula_in_ci"] and r["decoder_within_formula"] and not r["decoder_wrong_ok_not_pair"]
             for r in res)
    if a.json:
        print(json.dumps({"seed": a.seed, "trials": a.trials, "all_agree": ok, "cases": res}, indent=1))
    else:
        for r in res:
            print(f"{r['case']}: {r['copies']} copies, eps {r['eps_loss']}/{r['eps_gain']}: pairs {r['wrong_pairs']} "
                  f"of {r['trials']} = {r['wrong_pairs_rate']:.3g} (CI {r['ci'][0]:.3g}-{r['ci'][1]:.3g}), formula "
                  f"{r['formula']:.3g} ({'in' if r['formula_in_ci'] else 'OUTSIDE'}), naive C(N,2) P^2 "
                  f"{r['naive_pairs_bound']:.3g}; decoder wrong ok {r['decoder_wrong_ok']} "
                  f"(of {r['decoded']} decoded; {r['decoder_wrong_ok_not_pair']} without a wrong pair); {r['cpu_s']} s")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
