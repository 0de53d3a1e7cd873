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
    return data + [check.check_count(data, Q)]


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
        bad.pop(i)
    assert check.verify(bad, Q) is not None or len(bad) < len(counts)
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
    assert check.verify(bad, Q) is not None
    assert all(c.status != "ok" for c in decode_one(bad).copies)


def test_all_single_errors_and_swaps_exhaustively_for_short_messages():
    """Every 1- and 2-symbol message of the alphabet: all +-1 errors and the swap with the check."""
    for a in CHECKED.symbols:
        # two-symbol messages are digits or letters only (SPEC.md, Sect. 3; others are invalid)
        pool = [s for s in CHECKED.symbols if s.kind == a.kind] if a.kind in ("digit", "letter") else []
        for b in [None] + pool:
            data = [a.pulses] + ([b.pulses] if b else [])
            counts = data + [check.check_count(data, Q)]
            assert check.verify(counts, Q) is None
            for i in range(len(counts)):
                for d in (-1, 1):
                    bad = list(counts)
                    bad[i] += d
                    if bad[i] > 0:
                        assert check.verify(bad, Q) is not None, (counts, bad)
                if i + 1 < len(counts) and counts[i] != counts[i + 1]:
                    bad = list(counts)
                    bad[i], bad[i + 1] = bad[i + 1], bad[i]
                    assert check.verify(bad, Q) is not None, (counts, bad)


@SETTINGS
@given(st.data(), st.sampled_from(["dynamic", "fixed"]))
def test_checked_round_trip_through_the_timeline(data, scheme):
    trs = data.draw(st.lists(transmissions(CHECKED), min_size=1, max_size=3))
    tl = timeline.build_timeline(CHECKED, trs, scheme)
    for rec in tl.copies:  # every copy carries exactly one check symbol more
        assert len(rec.symbols) == len([n for n in trs[rec.transmission].per_led[rec.led]])
    n_rises = sum(len(e) // 2 for e in tl.edges)
    n_data = sum(CHECKED.symbol(n).pulses for r in tl.copies for n in r.symbols)
    n_check = sum(check.check_count([CHECKED.symbol(n).pulses for n in r.symbols], Q) for r in tl.copies)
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
    assert CHECKED.fingerprint != PAPER.fingerprint
    assert CODECS["paper-90-checked"].codebook() == CHECKED
    assert CODECS["paper-90-checked"].CHECK_MODULUS == 29


def test_check_values():
    # 0.258 as gyro x: digits 1 1 4 2 5 8 1 -> counts 6 6 9 7 10 13 6
    data = [6, 6, 9, 7, 10, 13, 6]
    s = sum(x * (i + 2) for i, x in enumerate(data)) % 29
    assert check.check_count(data, 29) == ((-s) % 29 or 29)
    assert check.verify(data + [check.check_count(data, 29)], 29) is None
    assert check.verify(data + [0], 29) is not None
    assert check.verify(data + [30], 29) is not None
    assert check.verify([7], 29) is not None
    with pytest.raises(EncodeError):
        check.check_count([5] * 28, 29)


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
    counts = np.array(data + [check.check_count(data, Q)])
    n = 60_000
    lost = rng.binomial(counts, eps, size=(n, counts.size))
    keep = np.all(lost < counts, axis=1) & np.any(lost > 0, axis=1)
    undetected = sum(1 for row in (counts - lost[keep]) if check.verify(row.tolist(), Q) is None)
    p_mc = undetected / n
    p = check.undetected_probability(data, Q, eps)
    sigma = (p * (1 - p) / n) ** 0.5
    print(f"seed={seed} eps={eps} n={n} monte_carlo={p_mc:.5f} formula={p:.5f}")
    assert abs(p_mc - p) < 5 * sigma + 1 / n, (seed, p_mc, p)
    assert p < 1 / Q  # never worse than a random residue


def test_formula_is_cubic_for_small_eps():
    data = [6, 6, 9, 7, 10, 13, 6]
    p1, p2 = (check.undetected_probability(data, Q, e) for e in (1e-3, 2e-3))
    # O(eps^4): lost pulses must give sum l_i w_i = 29 with every w_i <= 8, so at least 4 of them
    assert 15 < p2 / p1 < 17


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
