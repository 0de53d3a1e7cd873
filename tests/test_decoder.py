"""Reference decoder properties: encode -> timeline -> decode == message, under the jitter bound;
beyond the bound, and on cut streams, failure is reported (never a wrong 'ok')."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from npulse.protocol import messages
from npulse.protocol.decoder import decode_edges, vote_across_leds
from npulse.protocol.errors import DecodeArgumentError
from npulse.protocol.timeline import build_timeline

from protocol_strategies import codebooks, transmissions

SCHEMES = st.sampled_from(["dynamic", "fixed", "ascii"])


def _expected(trs):
    """[(transmission index, led, symbols)] for every LED that sends something."""
    return [(ti, led, names) for ti, tr in enumerate(trs) for led, names in enumerate(tr.per_led) if names]


def _check_exact(cb, trs, result):
    want = _expected(trs)
    got = sorted(result.messages, key=lambda m: (m.leds[0], m.start_us))
    by_led = {}
    for ti, led, names in want:
        by_led.setdefault(led, []).append(names)
    for led, seq in by_led.items():
        mine = [m for m in got if m.leds == (led,)]
        assert [m.symbols for m in mine] == seq
        assert all(m.status == "ok" and m.agree == m.copies == cb.link.redundancy for m in mine)
    assert len(got) == len(want)


@st.composite
def scenario(draw):
    cb = draw(codebooks())
    trs = draw(st.lists(transmissions(cb), min_size=1, max_size=4))
    return cb, trs, draw(SCHEMES)


@given(scenario())
def test_round_trip_exact(sc):
    cb, trs, scheme = sc
    tl = build_timeline(cb, trs, scheme)
    _check_exact(cb, trs, decode_edges(cb, tl.edges, scheme))


@given(scenario(), st.integers(0, 2**32 - 1))
def test_round_trip_under_jitter_bound(sc, seed):
    cb, trs, scheme = sc
    tl = build_timeline(cb, trs, scheme)
    rng = np.random.default_rng(seed)
    J = cb.link.jitter_us
    noisy = [e + rng.integers(-J, J + 1, size=e.size) for e in tl.edges]
    _check_exact(cb, trs, decode_edges(cb, noisy, scheme))


@given(scenario(), st.data())
def test_one_edge_beyond_bound_is_reported(sc, data):
    cb, trs, scheme = sc
    tl = build_timeline(cb, trs, scheme)
    led = data.draw(st.sampled_from([i for i, e in enumerate(tl.edges) if e.size]))
    e = tl.edges[led].copy()
    k = data.draw(st.integers(0, e.size - 1))
    J, L = cb.link.jitter_us, cb.link
    limit = min(L.t_on, L.t_off) - 1
    d = data.draw(st.integers(2 * J + 1, limit)) * data.draw(st.sampled_from([-1, 1]))
    e[k] += d
    edges = list(tl.edges)
    edges[led] = e
    result = decode_edges(cb, edges, scheme)
    t = int(e[k])
    hit = [c for c in result.copies if c.led == led and c.start_us - L.t_p <= t <= c.end_us + L.t_p]
    assert hit and any(c.status != "ok" for c in hit), hit
    truth = {names for _, l, names in _expected(trs) if l == led}
    for m in result.messages:
        if m.status == "ok" and m.leds == (led,):
            assert m.symbols in truth


@given(scenario(), st.floats(0.0, 1.0))
def test_cut_stream_is_incomplete_not_wrong(sc, frac):
    cb, trs, scheme = sc
    tl = build_timeline(cb, trs, scheme)
    last = max(int(e[-1]) for e in tl.edges if e.size)
    cut = int(frac * last)
    edges = [e[e <= cut] for e in tl.edges]
    result = decode_edges(cb, edges, scheme, end_us=cut)
    truth = {(led, names) for _, led, names in _expected(trs)}
    for m in result.messages:
        if m.status == "ok":
            assert (m.leds[0], m.symbols) in truth
    for c in result.copies:
        if c.status == "ok":
            assert (c.led, c.symbols) in truth


def test_voting_outvotes_a_corrupted_copy(paper90):
    tr = messages.mode1_value(paper90, "gyroscope", "x", 0.258)
    tl = build_timeline(paper90, [tr])
    e = tl.edges[0]
    # drop one pulse (two edges) of the first symbol of copy 2: "1" (6 pulses) becomes "0" (5)
    second = [c for c in tl.copies if c.led == 0][1]
    i = int(np.searchsorted(e, second.start_us))
    e = np.delete(e, [i, i + 1])
    result = decode_edges(paper90, [e], "dynamic")
    assert len(result.messages) == 1
    m = result.messages[0]
    assert m.status == "ok" and m.symbols == tr.per_led[0] and m.copies == 3 and m.agree == 2
    bad = [c for c in result.copies if c.symbols != tr.per_led[0]]
    assert len(bad) == 1  # reported, not dropped


def test_positional_vote_recovers_when_every_copy_differs(paper90):
    tr = messages.mode1_value(paper90, "gyroscope", "x", 0.258)
    tl = build_timeline(paper90, [tr])
    e = tl.edges[0]
    copies = [c for c in tl.copies if c.led == 0]
    drops = []
    for c, sym in zip(copies, range(3)):  # a different symbol loses its second pulse in each copy
        s = c.start_us + sum(paper90.symbol(n).pulses * 2000 + 10000 for n in c.symbols[:sym]) + 2000
        i = int(np.searchsorted(e, s))
        drops += [i, i + 1]
    e = np.delete(e, drops)
    result = decode_edges(paper90, [e], "dynamic")
    m = result.messages[0]
    # no copy reads the message whole, but every symbol is vouched for by the two copies without a
    # fault beside it (the 3 ms dark inside the faulty symbol is out of its band): agree = 2
    assert [c.vouched().count(False) for c in result.copies] == [1, 1, 1]
    assert m.status == "ok" and m.vote == "positional" and m.symbols == tr.per_led[0] and m.agree == 2


def test_copies_that_gained_the_same_pulse_do_not_outvote_the_right_one(paper90):
    """Issue 12/13 (uav-mode2-near-props seed 1003): a blade flash right after the sign digit of
    copies 1 and 3 made both read "2" for "1"; both copies were invalid (the symbol gap after the
    extra pulse is a t_p short), yet the positional vote over them reported the wrong value ok with
    agree 2. A copy is no evidence for the symbols beside its timing fault: only copy 2 vouches for
    the sign digit, so the message is not ok (before the fix: ok, '122451')."""
    tr = messages.mode2_values(paper90, "battery", {"x": 24.4821})
    sent = tr.per_led[0]
    assert sent == ("1", "1", "2", "4", "5", "1")
    tl = build_timeline(paper90, [tr])
    e = list(tl.edges[0])
    copies = [c for c in tl.copies if c.led == 0]
    L = paper90.link
    for c in (copies[0], copies[2]):  # one pulse more, on the pulse grid, after symbol 2's last pulse
        last = c.start_us + (paper90.symbol("1").pulses + paper90.symbol("1").pulses) * L.t_p + L.B - L.t_p
        e += [last + L.t_p, last + L.t_p + L.t_on]
    # copy 2: a pulse lost inside its exponent digit (another symbol, so copy 2 is invalid too)
    c = copies[1]
    s = c.start_us + sum(paper90.symbol(n).pulses * L.t_p + L.B for n in sent[:5]) + L.t_p
    e = [t for t in e if not s <= t <= s + L.t_on]
    e = np.array(sorted(e), dtype=np.int64)
    result = decode_edges(paper90, [e], "dynamic")
    assert [c.status for c in result.copies] == ["invalid"] * 3
    assert result.copies[0].symbols == result.copies[2].symbols == ("1", "2", "2", "4", "5", "1")
    (m,) = result.messages
    # per position, the copies that vouch: the sign digit and the digit after it only copy 2
    # (right), the exponent only copies 1 and 3 (right): the right value, but one copy for two digits
    assert (m.symbols, m.status, m.agree, m.vote) == (sent, "incomplete", 1, "positional")
    (m,) = decode_edges(paper90, [e], "dynamic", min_agree=1).messages
    assert (m.symbols, m.status) == (sent, "ok")


def test_one_copy_is_not_a_message_unless_asked(paper90):
    """The reference decoder says what it checked: one agreeing copy is ``incomplete`` (a lone copy
    of one symbol is what a single stray pulse makes), ``ok`` only with ``min_agree=1``."""
    tr = messages.mode3_ids(paper90)
    tl = build_timeline(paper90, [tr])
    first = [c for c in tl.copies if c.led == 1][0]
    e = tl.edges[1]
    one = e[(e >= first.start_us) & (e <= first.end_us)]
    (m,) = decode_edges(paper90, [one]).messages
    assert (m.status, m.symbols, m.agree) == ("incomplete", ("LED_2",), 1)
    assert m.reason == "only 1 of 3 copies agree"
    (m,) = decode_edges(paper90, [one], min_agree=1).messages
    assert (m.status, m.agree) == ("ok", 1)
    (m,) = decode_edges(paper90, [e]).messages
    assert (m.status, m.agree) == ("ok", 3)
    with pytest.raises(DecodeArgumentError, match="min_agree"):
        decode_edges(paper90, [e], min_agree=0)


def test_a_vote_across_leds_needs_two_agreeing_copies(paper90):
    """Mode 1: one LED's single copy is no more evidence across LEDs than on its own."""
    tr = messages.mode1_value(paper90, "accelerometer", "z", -9.81)
    tl = build_timeline(paper90, [tr])
    firsts = []
    for led in range(2):
        c = [c for c in tl.copies if c.led == led][0]
        e = tl.edges[led]
        firsts.append(e[(e >= c.start_us) & (e <= c.end_us)])
    m0 = decode_edges(paper90, [firsts[0]], min_agree=1).messages[0]
    m1 = replace(decode_edges(paper90, [firsts[1]], min_agree=1).messages[0], leds=(1,))
    bad = replace(m1, symbols=("1",) + m1.symbols[1:])
    (v,) = vote_across_leds(paper90, [m0, bad])
    assert v.status == "incomplete" and "only 1 copies" in v.reason
    (v,) = vote_across_leds(paper90, [m0, m1])
    assert v.status == "ok" and v.symbols == tr.per_led[0]


def test_mode1_vote_across_leds(paper90):
    tr = messages.mode1_value(paper90, "accelerometer", "z", -9.81)
    tl = build_timeline(paper90, [tr])
    edges = list(tl.edges)
    edges[2] = np.zeros(0, dtype=np.int64)  # one LED occluded
    result = decode_edges(paper90, edges, "dynamic")
    voted = vote_across_leds(paper90, result.messages)
    assert len(voted) == 1 and voted[0].leds == (0, 1, 3) and voted[0].content.value == -9.81


def test_empty_and_unsorted_input(paper90):
    assert decode_edges(paper90, [np.zeros(0, dtype=np.int64)] * 4).messages == []
    result = decode_edges(paper90, [np.array([0, 1000, 500, 1500])])
    assert result.messages[0].status == "invalid"


def test_unknown_pulse_count_is_invalid(hello):
    e = np.arange(2 * 20) * 1000  # 20 pulses: hello has 12 symbols
    result = decode_edges(hello, [e])
    assert result.copies[0].status == "invalid" and "no symbol has [20] pulses" in result.copies[0].reason


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_a_vouched_symbol_is_never_wrong_after_one_pulse_error(data):
    """One pulse lost or gained (on the pulse grid, next to a symbol) anywhere but at the open ends of
    the transmission (before copy 1, after copy R: SPEC.md Sect. 5, bounded gaps): every symbol a
    copy vouches for is the one sent, and no message is ok and wrong."""
    from npulse.protocol.generated import Paper90Codec

    cb = Paper90Codec.codebook()
    value = data.draw(st.floats(-9.9e5, 9.9e5, allow_nan=False).filter(lambda v: abs(v) > 1e-3))
    tr = (messages.mode1_value(cb, "gyroscope", "z", value) if data.draw(st.booleans())
          else messages.mode2_values(cb, "battery", {"x": value}))
    sent = tr.per_led[0]
    tl = build_timeline(cb, [tr])
    e = tl.edges[0]
    rises = e[0::2]
    L = cb.link
    if data.draw(st.booleans()):  # lose pulse k (not the transmission's first or last pulse)
        k = data.draw(st.integers(1, rises.size - 2))
        e = np.delete(e, [2 * k, 2 * k + 1])
    else:  # gain a pulse one t_p before or after pulse k, in a dark that is not inside a symbol
        k = data.draw(st.integers(0, rises.size - 1))
        t = int(rises[k]) + data.draw(st.sampled_from([-L.t_p, L.t_p]))
        if t <= int(rises[0]) or t >= int(rises[-1]) or np.any(np.abs(rises - t) < L.t_p):
            return
        e = np.sort(np.concatenate([e, [t, t + L.t_on]]))
    result = decode_edges(cb, [e], "dynamic")
    for c in result.copies:
        if len(c.symbols) == len(sent):
            assert all(s == want for s, want, v in zip(c.symbols, sent, c.vouched()) if v), (c, sent)
    assert not any(m.status == "ok" and m.symbols != sent for m in result.messages)
