"""The per-message undetected-error probability (SPEC.md Sect. 1, "Per message"; issue 13).

``check.undetected_power_sum`` (S_j = sum over undetected error vectors e of P(e)^j, by a dynamic
programme over residues) equals brute-force enumeration over every (gain, loss) pattern of every
symbol, judged by ``CheckRule.verify`` itself, for small codes and rates (hypothesis);
``check.wrong_message_probability`` equals sum_e P(N_e >= 2) from the same enumeration; and a
seeded Monte-Carlo run of the per-pulse model through the decoder's check, agreement and vote
(``benchmarks/check_bound.py``) lands within a 99.9 % binomial interval of the formula, where the
old bound C(N, 2) P_u^2 does not.
"""

from __future__ import annotations

import importlib.util
import json
import sys
from itertools import product
from math import comb

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from npulse.protocol import check

from protocol_fixtures import ROOT


def _bound_module():
    spec = importlib.util.spec_from_file_location("check_bound", ROOT / "benchmarks" / "check_bound.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("check_bound", mod)  # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


def brute_force(data, rule, eps_loss, eps_gain):
    """[(P(e), received counts)] of every error vector e != 0 with every symbol kept, from every
    (gain, loss) pattern per symbol, whose received counts pass ``rule.verify``."""
    sent = list(data) + [rule.check_count(data)]
    per = []
    for x in sent:
        pats = []
        for g in range(x + 1):
            for l in range(x + 1):
                p = comb(x, g) * eps_gain ** g * (1 - eps_gain) ** (x - g) * comb(x, l) * eps_loss ** l * (1 - eps_loss) ** (x - l)
                pats.append((g - l, p))
        per.append(pats)
    out: dict[tuple, float] = {}
    for combo in product(*per):
        recv = tuple(x + d for x, (d, _) in zip(sent, combo))
        if recv == tuple(sent) or min(recv) < 1 or rule.verify(list(recv)) is not None:
            continue
        p = 1.0
        for _, pp in combo:
            p *= pp
        out[recv] = out.get(recv, 0.0) + p
    return list(out.values())


@st.composite
def small_codes(draw):
    q = draw(st.sampled_from([3, 5, 7]))
    q_digit = draw(st.sampled_from([None, 3, 5]))
    digits = frozenset(draw(st.sets(st.integers(1, 3), max_size=2))) if q_digit else frozenset()
    rule = check.CheckRule(q, q_digit, digits)
    n = draw(st.integers(1, 2))
    data = draw(st.lists(st.integers(1, 3), min_size=n, max_size=n))
    if n > check.max_data_symbols(rule.modulus(data)):
        data = data[:1]
    rate = st.sampled_from([0.0, 0.01, 0.1, 0.3, 0.5])
    return rule, data, draw(rate), draw(rate)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small_codes(), st.integers(1, 3))
def test_power_sum_equals_brute_force(code, power):
    rule, data, el, eg = code
    ps = brute_force(data, rule, el, eg)
    want = sum(p ** power for p in ps)
    assert check.undetected_power_sum(data, rule, el, eg, power) == pytest.approx(want, rel=1e-9, abs=0)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small_codes(), st.integers(2, 5))
def test_message_probability_is_sum_of_pair_events(code, copies):
    rule, data, el, eg = code
    ps = brute_force(data, rule, el, eg)
    # P(N_e >= 2) summed term by term (1 - (1-p)^N - N p (1-p)^(N-1) would cancel for a small p)
    want = sum(comb(copies, k) * p ** k * (1 - p) ** (copies - k) for p in ps for k in range(2, copies + 1))
    got = check.wrong_message_probability(data, rule, el, eg, copies)
    assert got == pytest.approx(want, rel=1e-7, abs=0)
    assert got <= comb(copies, 2) * sum(p * p for p in ps) * (1 + 1e-9) + 1e-18


def test_modulus_switch_is_counted():
    """LED_4 = [4, 21] (mod 29) with 1 pulse gained and 14 of the check's lost reads [5, 7], which
    passes mod 17 (5 is the digit 0's count): the DP follows the received modulus."""
    from npulse.protocol.codebook import load_codebook

    rule = check.rule_of(load_codebook(ROOT / "codebooks" / "paper-90-checked.yaml"))
    assert rule.check_count([4]) == 21 and rule.verify([5, 7]) is None
    with_switch = check.undetected_power_sum([4], rule, 0.5, 0.5, 1)
    without = check.undetected_power_sum([4], check.CheckRule(rule.q), 0.5, 0.5, 1)
    assert with_switch != pytest.approx(without, rel=1e-6)


@pytest.mark.parametrize("index,trials", [(0, 20000), (7, 4000)])
def test_monte_carlo_matches_formula(index, trials):
    """LED_2 on one LED at eps 0.2 / 0.2 and a predefined message voted over 4 LEDs at 0.1 / 0.1
    (seed 13): the count of transmissions with two passing copies carrying the same wrong counts
    brackets the formula (99.9 % Clopper-Pearson), the reference decoder's wrong ok messages do not
    exceed it and come only from such pairs, and the old bound C(N, 2) P_u^2 is rejected."""
    B = _bound_module()
    r = B.run_case(B.CASES[index], trials, 13, index, single=60, control=20)
    assert r["wrong_pairs"] >= 20, r
    assert r["formula_in_ci"], r
    assert not r["ci"][0] <= r["naive_pairs_bound"] <= r["ci"][1], r
    assert r["decoder_within_formula"] and r["decoder_wrong_ok_not_pair"] == 0, r
    assert 0 < r["decoder_wrong_ok"] <= r["wrong_pairs"], r


def _summary_module():
    spec = importlib.util.spec_from_file_location("check_summary", ROOT / "benchmarks" / "check_summary.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("check_summary", mod)
    spec.loader.exec_module(mod)
    return mod


def test_summary_separates_another_leds_copy_and_counts_same_content_pairs():
    """check_summary on a synthetic mode-3 run: two copies of LED_4 read as LED_3's correct copy
    [3, 23] (another LED's codeword, not a count error) and one copy the model cannot make; the pair of equal
    wrong copies is found, the other LED's copies are taken out of the rates, and the LED-ID bound
    is the worst over the four IDs at the measured rate."""
    S = _summary_module()
    det = [{"led": 3, "start_us": 1000, "sent": [4, 21], "counts": [3, 23], "track": 1, "px_to_leds": []},
           {"led": 3, "start_us": 93000, "sent": [4, 21], "counts": [3, 23], "track": 1, "px_to_leds": []},
           {"led": 0, "start_us": 5000000, "sent": [1, 27], "counts": [1, 56], "track": 2, "px_to_leds": []}]
    row = {"config": "uav-60m-mode3", "mode": 3, "codebook": "paper-90-checked", "seed": 1, "duration_s": 1.0,
           "t_p_us": 2000, "messages_sent": 4, "messages_ok": 4, "ok_messages_out": 4, "wrong_ok": 0, "phantom_ok": 0,
           "wall_s": 1.0, "timed_copies": 100, "timed_pulses": 2500, "timed_pulses_lost": 5, "timed_pulses_gained": 33,
           "timed_structure_errors": 1, "timed_undetected_copies": 3, "timed_undetected_detail": det}
    s = S.summarize([row])["uav-60m-mode3"]
    # [1, 27] -> [1, 56]: 29 pulses gained in a check of 27 (at most 27 under the model): implausible
    assert s["cross_copies"] == {"copies": 3, "another_source": 2, "implausible": 1, "pulses": 78, "lost": 2,
                                 "gained": 33}
    sw = s["same_wrong"]
    assert (sw["pairs_in_one_message"], sw["pairs_same_counts"], sw["pairs_same_counts_not_cross"]) == (1, 1, 0)
    from npulse.protocol import check
    from npulse.protocol.codebook import load_codebook

    rule = check.rule_of(load_codebook(ROOT / "codebooks" / "paper-90-checked.yaml"))
    kinds = s["per_message"]["kinds"]
    assert list(kinds) == ["led_id"] and kinds["led_id"]["copies"] == 3
    want = max(check.wrong_message_probability([k], rule, 5 / 2500, 33 / 2500, 3) for k in range(1, 5))
    assert kinds["led_id"]["at_rate"]["worst"] == pytest.approx(want, rel=1e-9, abs=0)
    only = s["per_message_count_errors_only"]["kinds"]["led_id"]["at_rate"]["worst"]
    assert only == pytest.approx(max(check.wrong_message_probability([k], rule, 3 / 2422, 1 - 0.05 ** (1 / 2422), 3)
                                     for k in range(1, 5)), rel=1e-9, abs=0)


def test_summary_reader_names_the_line_of_a_bad_record(tmp_path):
    """A runs file with a line that is not JSON, not an object, or lacks a field the summary reads is
    an error naming file:line (not a KeyError in the summary)."""
    S = _summary_module()
    good = {k: 0 for k in S.REQUIRED} | {"config": "c", "codebook": "paper-90-checked"}
    for bad, what in (("{not json", "not a JSON line"), ("[1, 2]", "not a run record"),
                      (json.dumps({k: v for k, v in good.items() if k != "wrong_ok"}), "run record without wrong_ok")):
        f = tmp_path / "runs.jsonl"
        f.write_text(json.dumps(good) + "\n\n" + bad + "\n")
        with pytest.raises(ValueError, match=rf"runs.jsonl:3: {what}"):
            list(S.read([f]))
    f.write_text(json.dumps(good) + "\n")
    assert list(S.read([f])) == [good]
