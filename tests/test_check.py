"""The checked framing (SPEC.md, Sect. 1 "Checked framing", Sect. 5 "Bounded gaps"; issue 13).

Properties: every single pulse gained or lost in any symbol and every adjacent swap makes the copy
fail in the reference decoder; checked transmissions round-trip through the timeline model; the
paper codebook's framing is unchanged; the analytic undetected-error probability matches a seeded
Monte-Carlo run of ``check.verify``.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from npulse.protocol import check, decoder, messages, timeline
from npulse.protocol.codebook import load_codebook, parse_codebook
from npulse.protocol.errors import CodebookError, EncodeError
from npulse.protocol.generated import CODECS

from protocol_fixtures import PAPER90, ROOT
from protocol_strategies import transmissions

CHECKED = load_codebook(ROOT / "codebooks" / "paper-90-checked.yaml")
PAPER = load_codebook(PAPER90)
Q = CHECKED.link.check_modulus
QD = CHECKED.link.check_modulus_digit
RULE = check.rule_of(CHECKED)
SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def copy_edges_from_counts(counts, start=0):
    """Dynamic-timing edges of one copy with exactly these pulse counts (µs)."""
    L = CHECKED.link
    parts, s = [], start
    for p in counts:
        parts.append(timeline.symbol_pulse_edges(s, p, L.t_p, L.t_on))
        s += p * L.t_p + L.B
    return np.concatenate(parts)


def decode_one(counts):
    return decoder.decode_edges(CHECKED, [copy_edges_from_counts(counts)], start_us=-10**6)


def sent_counts(names):
    data = [CHECKED.symbol(n).pulses for n in names]
    return data + [RULE.check_count(data)]


def led_messages(tr):
    return [m for m in tr.per_led if m]


@SETTINGS
@given(st.data())
def test_every_single_pulse_error_is_caught(data):
    tr = data.draw(transmissions(CHECKED))
    names = data.draw(st.sampled_from(led_messages(tr)))
    counts = sent_counts(names)
    assert [c.status for c in decode_one(counts).copies] == ["ok"]
    i = data.draw(st.integers(0, len(counts) - 1))
    d = data.draw(st.sampled_from([-1, 1]))
    bad = list(counts)
    bad[i] += d
    if bad[i] == 0:  # the symbol vanished: its neighbours' gaps merge (a structure error, not a count)
        # only a 1-pulse check symbol can vanish in a message that passes (data symbols of longer
        # messages have >= 5 pulses, a lone LED_1 leaves only the check). Then the dark after the
        # copy grows by B + t_p: the gap bands catch it when another copy follows (SPEC.md Sect. 1,
        # "not covered": at the open end of a transmission only the check, 1 in q, stands against it)
        assert i == len(counts) - 1 or len(counts) == 2
        L = CHECKED.link
        e = copy_edges_from_counts(bad[:i] + bad[i + 1:])
        nxt = copy_edges_from_counts(counts, int(e[-1]) - L.t_on + L.t_p + L.B + L.t_p + L.G) if i == len(counts) - 1 \
            else copy_edges_from_counts(counts, int(e[-1]) - L.t_on + L.t_p + L.G)
        res = decoder.decode_edges(CHECKED, [np.concatenate([e, nxt])], start_us=-10**6)
        assert res.copies[0].status != "ok", (counts, bad, res.copies)
        return
    assert RULE.verify(bad) is not None
    result = decode_one(bad)
    assert result.copies and all(c.status != "ok" for c in result.copies), (counts, bad, result.copies)


@SETTINGS
@given(st.data())
def test_every_adjacent_swap_is_caught(data):
    tr = data.draw(transmissions(CHECKED))
    names = data.draw(st.sampled_from(led_messages(tr)))
    counts = sent_counts(names)
    pairs = [i for i in range(len(counts) - 1) if counts[i] != counts[i + 1]]
    if not pairs:
        return
    i = data.draw(st.sampled_from(pairs))
    bad = list(counts)
    bad[i], bad[i + 1] = bad[i + 1], bad[i]
    assert RULE.verify(bad) is not None
    assert all(c.status != "ok" for c in decode_one(bad).copies)


def test_all_single_errors_and_swaps_exhaustively_for_short_messages():
    """Every 1- and 2-symbol message of the alphabet: all +-1 errors and the swap with the check."""
    for a in CHECKED.symbols:
        # two-symbol messages are digits or letters only (SPEC.md, Sect. 3; others are invalid)
        pool = [s for s in CHECKED.symbols if s.kind == a.kind] if a.kind in ("digit", "letter") else []
        for b in [None] + pool:
            data = [a.pulses] + ([b.pulses] if b else [])
            counts = data + [RULE.check_count(data)]
            assert RULE.verify(counts) is None
            for i in range(len(counts)):
                for d in (-1, 1):
                    bad = list(counts)
                    bad[i] += d
                    if bad[i] > 0:
                        assert RULE.verify(bad) is not None, (counts, bad)
                if i + 1 < len(counts) and counts[i] != counts[i + 1]:
                    bad = list(counts)
                    bad[i], bad[i + 1] = bad[i + 1], bad[i]
                    assert RULE.verify(bad) is not None, (counts, bad)


@SETTINGS
@given(st.data(), st.sampled_from(["dynamic", "fixed"]))
def test_checked_round_trip_through_the_timeline(data, scheme):
    trs = data.draw(st.lists(transmissions(CHECKED), min_size=1, max_size=3))
    tl = timeline.build_timeline(CHECKED, trs, scheme)
    for rec in tl.copies:  # every copy carries exactly one check symbol more
        assert len(rec.symbols) == len([n for n in trs[rec.transmission].per_led[rec.led]])
    n_rises = sum(len(e) // 2 for e in tl.edges)
    n_data = sum(CHECKED.symbol(n).pulses for r in tl.copies for n in r.symbols)
    n_check = sum(RULE.check_count([CHECKED.symbol(n).pulses for n in r.symbols]) for r in tl.copies)
    assert n_rises == n_data + n_check
    result = decoder.decode_edges(CHECKED, tl.edges, scheme, end_us=tl.end_us, start_us=-10**6)
    assert all(c.status == "ok" for c in result.copies)
    got = sorted((m.led, m.symbols) for m in result.messages)
    want = sorted((led, tuple(names)) for tr in trs for led, names in enumerate(tr.per_led) if names)
    assert got == want
    assert all(m.agree == CHECKED.link.redundancy for m in result.messages)


@SETTINGS
@given(st.data())
def test_paper_codebook_framing_is_unchanged(data):
    """paper-90 sends no check symbol: the rising edges are exactly the data pulses, as before."""
    trs = data.draw(st.lists(transmissions(PAPER), min_size=1, max_size=3))
    tl = timeline.build_timeline(PAPER, trs)
    assert sum(len(e) // 2 for e in tl.edges) == sum(PAPER.symbol(n).pulses for r in tl.copies for n in r.symbols)
    assert all(c.status == "ok" for c in decoder.decode_edges(PAPER, tl.edges, end_us=tl.end_us).copies)


def test_paper_fingerprint_and_canonical_unchanged():
    # value before issue 13 (protocol/generated/paper_90.py at the merge base)
    assert PAPER.fingerprint == "cd0160714ff9cd85"
    assert "check_modulus" not in PAPER.canonical()["link"]
    assert CHECKED.canonical()["link"]["check_modulus"] == 29
    assert CHECKED.canonical()["link"]["check_modulus_digit"] == 17
    assert "check_modulus_digit" not in PAPER.canonical()["link"]
    assert CHECKED.fingerprint != PAPER.fingerprint
    assert CODECS["paper-90-checked"].codebook() == CHECKED
    assert CODECS["paper-90-checked"].CHECK_MODULUS == 29
    assert CODECS["paper-90-checked"].CHECK_MODULUS_DIGIT == 17


def test_check_values():
    # 0.258 as gyro x: digits 1 1 4 2 5 8 1 -> counts 6 6 9 7 10 13 6; a copy with digits: mod q_d = 17
    data = [6, 6, 9, 7, 10, 13, 6]
    s = sum(x * (i + 2) for i, x in enumerate(data)) % 17
    assert RULE.modulus(data) == 17 and RULE.check_count(data) == ((-s) % 17 or 17)
    assert RULE.verify(data + [RULE.check_count(data)]) is None
    assert RULE.verify(data + [0]) is not None
    assert RULE.verify(data + [18]) is not None
    assert RULE.verify([7]) is not None
    # LED IDs, predefined messages and letters: mod q = 29
    assert RULE.modulus([3]) == 29 and RULE.modulus([15]) == 29 and RULE.modulus([65, 66]) == 29
    assert RULE.check_count([15]) == ((-30) % 29 or 29)
    with pytest.raises(EncodeError):
        check.check_count([5] * 28, 29)
    with pytest.raises(EncodeError):
        RULE.check_count([5] * 16)  # a digit copy carries at most q_d - 2 = 15 data symbols


def test_voting_does_not_combine_failed_copies():
    """Three copies, each with a different digit off by one: positional repair would restore the
    message in the paper framing; checked, every copy fails and nothing is ok."""
    names = messages.mode1_value(CHECKED, "gyroscope", "x", 0.258).per_led[0]
    counts = sent_counts(names)
    L = CHECKED.link
    parts, s = [], 0
    for c in range(3):
        bad = list(counts)
        bad[c + 2] += 1
        e = copy_edges_from_counts(bad, s)
        parts.append(e)
        s = int(e[-1]) - L.t_on + L.t_p + L.G
    res = decoder.decode_edges(CHECKED, [np.concatenate(parts)], start_us=-10**6)
    assert [c.status for c in res.copies] == ["invalid"] * 3
    assert [m.status for m in res.messages] == ["invalid"]


@pytest.mark.parametrize("eps", [0.03, 0.15])
def test_undetected_probability_matches_monte_carlo(eps):
    seed = 1301
    rng = np.random.default_rng(seed)
    data = [6, 6, 9, 7, 10, 13, 6]
    q = RULE.modulus(data)
    counts = np.array(data + [RULE.check_count(data)])
    n = 60_000
    lost = rng.binomial(counts, eps, size=(n, counts.size))
    keep = np.all(lost < counts, axis=1) & np.any(lost > 0, axis=1)
    undetected = sum(1 for row in (counts - lost[keep]) if RULE.verify(row.tolist()) is None)
    p_mc = undetected / n
    p = check.undetected_probability(data, q, eps)
    sigma = (p * (1 - p) / n) ** 0.5
    print(f"seed={seed} eps={eps} n={n} monte_carlo={p_mc:.5f} formula={p:.5f}")
    assert abs(p_mc - p) < 5 * sigma + 1 / n, (seed, p_mc, p)
    assert p < 1 / q  # never worse than a random residue


@pytest.mark.parametrize("eps_loss, eps_gain", [(0.04, 0.02), (0.1, 0.05)])
def test_gain_loss_probability_matches_monte_carlo(eps_loss, eps_gain):
    """The loss-and-gain formula against a seeded Monte-Carlo run of the decoder's CheckRule.verify
    (with the modulus chosen from the received counts, as the decoder does)."""
    seed = 1302
    rng = np.random.default_rng(seed)
    data = [6, 6, 9, 7, 10, 13, 6]
    counts = np.array(data + [RULE.check_count(data)])
    n = 60_000
    lost = rng.binomial(counts, eps_loss, size=(n, counts.size))
    gained = rng.binomial(counts, eps_gain, size=(n, counts.size))
    got = counts - lost + gained
    keep = np.all(got > 0, axis=1) & np.any(got != counts, axis=1)
    undetected = sum(1 for row in got[keep] if RULE.verify(row.tolist()) is None)
    p_mc = undetected / n
    p = check.undetected_probability_gl(data, RULE.modulus(data), eps_loss, eps_gain, max_gain=8)
    sigma = (p * (1 - p) / n) ** 0.5
    print(f"seed={seed} eps_loss={eps_loss} eps_gain={eps_gain} n={n} monte_carlo={p_mc:.5f} formula={p:.5f}")
    assert abs(p_mc - p) < 5 * sigma + 2 / n, (seed, p_mc, p)
    # with gains 0 the two formulas agree
    assert check.undetected_probability_gl(data, 17, eps_loss, 0.0) == pytest.approx(
        check.undetected_probability(data, 17, eps_loss), rel=1e-9)


def test_formula_order_for_small_eps():
    data = [6, 6, 9, 7, 10, 13, 6]
    p1, p2 = (check.undetected_probability(data, QD, e) for e in (1e-3, 2e-3))
    # O(eps^3): lost pulses must give sum l_i w_i = 17 with every w_i <= 8, so at least 3 of them
    assert 7 < p2 / p1 < 9
    g1, g2 = (check.undetected_probability_gl(data, QD, e, e) for e in (1e-3, 2e-3))
    # with gains too: still 3 (w_a + w_b = w_c), never 1 or 2 (all 8 weights, sums and doubles < 17)
    assert 7 < g2 / g1 < 9


@SETTINGS
@given(st.data())
def test_every_double_pulse_error_in_a_value_is_caught(data):
    """Mode-1 and mode-2 values (mod q_d = 17, weights 1..8): any two pulses gained or lost."""
    tr = data.draw(transmissions(CHECKED))
    names = data.draw(st.sampled_from(led_messages(tr)))
    counts = sent_counts(names)
    if RULE.modulus(counts[:-1]) != QD:
        return
    i, j = data.draw(st.integers(0, len(counts) - 1)), data.draw(st.integers(0, len(counts) - 1))
    di, dj = data.draw(st.sampled_from([-1, 1])), data.draw(st.sampled_from([-1, 1]))
    bad = list(counts)
    bad[i] += di
    bad[j] += dj
    if bad == counts or min(bad) < 1:
        return
    assert RULE.verify(bad) is not None, (counts, bad)


def test_per_kind_modulus_cross_cases_exhaustively():
    """Every one-symbol message: each +-1 on the data or the check and the data/check swap is caught,
    also where the error moves the copy between q (29) and q_d (17); digits keep q_d."""
    for s in CHECKED.symbols:
        sent = [s.pulses, RULE.check_count([s.pulses])]
        assert RULE.modulus([s.pulses]) == (QD if s.kind == "digit" else Q)
        for b in ([sent[0] - 1, sent[1]], [sent[0] + 1, sent[1]], [sent[0], sent[1] - 1], [sent[0], sent[1] + 1],
                  sent[::-1]):
            if min(b) >= 1 and b != sent:
                assert RULE.verify(b) is not None, (s.name, sent, b)


@pytest.mark.parametrize("qd, why", [(15, "not a prime"), (7, "span of the digits"), (31, "passes the check when received as [5, 21]"),
                                      (67, "letter")])
def test_check_modulus_digit_validation_names_the_line(qd, why):
    text = (ROOT / "codebooks" / "paper-90-checked.yaml").read_text().replace("check_modulus_digit: 17",
                                                                             f"check_modulus_digit: {qd}")
    line = next(i for i, l in enumerate(text.splitlines(), 1) if "check_modulus_digit" in l)
    with pytest.raises(CodebookError) as exc:
        parse_codebook(text, "x.yaml")
    assert f"x.yaml:{line}" in str(exc.value) and why in str(exc.value), str(exc.value)


def test_check_modulus_digit_needs_check_modulus():
    text = (ROOT / "codebooks" / "paper-90-checked.yaml").read_text().replace("  check_modulus: 29", "")
    with pytest.raises(CodebookError) as exc:
        parse_codebook(text, "x.yaml")
    assert "needs link.check_modulus" in str(exc.value)


def test_bounded_gaps_at_the_stream_start():
    tl = timeline.build_timeline(CHECKED, [messages.mode3_ids(CHECKED)])
    short = decoder.decode_edges(CHECKED, tl.edges, start_us=-5000)
    assert {c.status for c in short.copies if c.start_us == 0} == {"incomplete"}
    long = decoder.decode_edges(CHECKED, tl.edges, start_us=-40_000)
    assert all(c.status == "ok" for c in long.copies)


def test_boundary_dark_between_the_classes_is_invalid():
    tl = timeline.build_timeline(CHECKED, [messages.mode3_ids(CHECKED)])
    e = tl.edges[0].copy()
    rec = [r for r in tl.copies if r.led == 0]
    shift = e >= rec[1].start_us
    e[shift] += 20_000  # copy gap 31 ms -> 51 ms: neither G nor G_T
    res = decoder.decode_edges(CHECKED, [e], start_us=-10**6)
    assert [c.status for c in res.copies][:2] == ["invalid", "invalid"]


@pytest.mark.parametrize("q, why", [(27, "not a prime"), (23, "span of kind 'letter'"), (97, "largest pulse count")])
def test_check_modulus_validation_names_the_line(q, why):
    text = (ROOT / "codebooks" / "paper-90-checked.yaml").read_text().replace("check_modulus: 29", f"check_modulus: {q}")
    line = next(i for i, l in enumerate(text.splitlines(), 1) if "check_modulus" in l)
    with pytest.raises(CodebookError) as exc:
        parse_codebook(text, "x.yaml")
    assert f"x.yaml:{line}" in str(exc.value) and why in str(exc.value)


def test_ascii_refuses_the_checked_codebook():
    with pytest.raises(EncodeError):
        timeline.build_timeline(CHECKED, [messages.mode3_ids(CHECKED)], "ascii")


def test_encode_reports_the_per_kind_check_pulses():
    """`npulse encode --json` names the check symbol's pulses by the codebook's rule (mod 17 for a value)."""
    import json
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "npulse", "encode", "--codebook",
                          str(ROOT / "codebooks" / "paper-90-checked.yaml"), "--mode", "1", "--sensor", "gyroscope",
                          "--axis", "x", "--value", "0.258", "--json"], capture_output=True, text=True, check=True).stdout
    led = json.loads(out)["leds"][0]
    assert led["pulses"] == [6, 6, 9, 7, 10, 13, 6]
    assert led["check_pulses"] == RULE.check_count(led["pulses"]) == 6


def test_a_copy_that_failed_its_check_does_not_agree():
    """Copy 1: a wrong value whose check passes; copy 2: the same wrong data, its check off by one;
    copy 3: lost. The failed copy must not count as agreement (else min_agree = 2 passes a lie)."""
    names = messages.mode1_value(CHECKED, "gyroscope", "x", 0.258).per_led[0]
    wrong = [CHECKED.symbol(n).pulses for n in names]
    wrong[4] += 1  # another digit: a wrong value
    good = wrong + [RULE.check_count(wrong)]
    bad = good[:-1] + [good[-1] % QD + 1]
    L = CHECKED.link
    e1 = copy_edges_from_counts(good, 0)
    e2 = copy_edges_from_counts(bad, int(e1[-1]) - L.t_on + L.t_p + L.G)
    res = decoder.decode_edges(CHECKED, [np.concatenate([e1, e2])], start_us=-10**6)
    assert [c.status for c in res.copies] == ["ok", "invalid"]
    (m,) = res.messages
    assert m.status == "incomplete" and m.agree == 1  # one agreeing copy: not ok (decode_edges' min_agree = 2)
    assert "only 1 of 3 copies agree" in m.reason
    (m,) = decoder.decode_edges(CHECKED, [np.concatenate([e1, e2])], start_us=-10**6, min_agree=1).messages
    assert m.status == "ok" and m.agree == 1  # single-copy acceptance asked for: the failed copy still does not agree
