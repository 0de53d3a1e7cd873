"""A 1-pulse check symbol that vanishes after a transmission's last copy (SPEC.md Sect. 1, "Checked
framing", the open end; issue 13).

Inside a transmission the gap bands see a vanished symbol (the dark after the copy grows by
B + t_p); after copy R the dark is unbounded, so the copy simply ends one symbol early and its last
data symbol is read as the check. These tests pin down what then happens: which messages can pass
(only paper-90-checked mode-1 values whose exponent digit is 7, read as a *mode-2* value), and that
the receiver still never reports it ok (2 agreeing copies; mode-2 values are not voted across LEDs),
while the reference decoder alone (no agreement rule) does report such a lone copy ok.
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from npulse.host.receiver import Receiver, ReceiverConfig
from npulse.protocol import check, decoder, messages, timeline
from npulse.protocol.codebook import load_codebook

from protocol_fixtures import ROOT
from protocol_strategies import transmissions
from receiver_synth import render

CHECKED = load_codebook(ROOT / "codebooks" / "paper-90-checked.yaml")
DRONES = load_codebook(ROOT / "codebooks" / "paper-90-drones.yaml")
SETTINGS = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
LED = (400, 300)
# gyroscope x = -9.87e-7: float5 3 9 8 7 (exponent digit 7 = 12 pulses); its check mod 17 is 1 pulse
VALUE = -9.87e-7


def sent_counts(cb, names, drone=None):
    data = ([drone] if cb.link.drone_ids is not None else []) + [cb.symbol(n).pulses for n in names]
    return data + [check.rule_of(cb).check_count(data)]


def copy_edges(cb, counts, start=0):
    L = cb.link
    parts, s = [], start
    for p in counts:
        parts.append(timeline.symbol_pulse_edges(s, p, L.t_p, L.t_on))
        s += p * L.t_p + L.B
    return np.concatenate(parts)


def lone_copy(cb, counts):
    """The reference decoder on one copy in a long dark at both ends (the open end of a transmission)."""
    res = decoder.decode_edges(cb, [copy_edges(cb, counts)], start_us=-10**6)
    return res.copies[0], res.messages[0]


@SETTINGS
@given(st.data())
def test_what_passes_when_the_last_copy_loses_a_one_pulse_check(data):
    """Any message of either codebook whose check is 1 pulse, with that pulse gone: the copy is not
    ok, or (paper-90-checked only) a mode-1 value with exponent digit 7 reads as a mode-2 value."""
    cb = data.draw(st.sampled_from([CHECKED, DRONES]))
    tr = data.draw(transmissions(cb))
    names = data.draw(st.sampled_from([m for m in tr.per_led if m]))
    drone = data.draw(st.integers(1, cb.link.drone_ids)) if cb.link.drone_ids is not None else None
    counts = sent_counts(cb, names, drone)
    if counts[-1] != 1:
        return
    c, m = lone_copy(cb, counts[:-1])
    passed = c.status == "ok" and m.status == "ok"
    assert not passed or (cb is CHECKED and tr.mode == 1 and len(names) == 7 and names[-1] == "7"
                          and m.content.kind == "value2"), (cb.name, names, counts, c, m)


def test_the_mode1_values_that_pass_truncated_are_exactly_those_with_exponent_digit_7():
    """Algebra (SPEC.md): with k = 1, dropping it leaves S' = -1 - 7 x_7 (mod 17), zero iff x_7 = 12
    pulses (digit 7). Over every sign code and last digit, with the check 1 (by choice of
    d3): it passes iff the last digit is 7. paper-90-drones (q = 29, weights shift by the header)
    needs x_8 = 18 pulses, no digit: never."""
    rule = check.rule_of(CHECKED)
    seen = set()
    for sign in "1234":
        for e in "0123456789":
            for d3 in "0123456789":
                names = ("1", "1", sign, "2", "5", d3, e)
                counts = sent_counts(CHECKED, names)
                if counts[-1] != 1:
                    continue
                seen.add(e)
                assert (rule.verify(counts[:-1]) is None) == (e == "7"), names
    assert "7" in seen and len(seen) >= 5
    drule = check.rule_of(DRONES)
    for d in range(1, DRONES.link.drone_ids + 1):
        for e in "0123456789":
            for d3 in "0123456789":
                counts = sent_counts(DRONES, ("1", "1", "1", "2", "5", d3, e), d)
                if counts[-1] == 1:
                    assert drule.verify(counts[:-1]) is not None


def _transmission_edges(cb, value):
    tr = messages.mode1_value(cb, "gyroscope", "x", value, start_us=300_000)
    tl = timeline.build_timeline(cb, [tr])
    return tr.per_led[0], tl.edges[0]


def test_the_reference_decoder_outvotes_the_truncated_copy_and_a_lone_one_is_not_ok():
    want, e = _transmission_edges(CHECKED, VALUE)
    assert sent_counts(CHECKED, want)[-1] == 1
    cut = e[:-2]  # copy 3's 1-pulse check vanished: the LED stays dark after it
    res = decoder.decode_edges(CHECKED, [cut], start_us=0)
    assert [c.status for c in res.copies] == ["ok", "ok", "ok"]
    assert res.copies[2].symbols == want[:-1]  # copy 3 reads as 6 digits: a mode-2 value, wrong
    (m,) = res.messages
    assert (m.symbols, m.status, m.agree, m.copies) == (want, "ok", 2, 3)  # the vote keeps the truth
    # copies 1 and 2 lost whole, copy 3 alone: one copy is not a message (decode_edges' min_agree = 2)
    n3 = sum(sent_counts(CHECKED, want)) * 4  # edges of copies 1 and 2 (2 per pulse)
    alone = decoder.decode_edges(CHECKED, [cut[n3:]], start_us=0)
    (m,) = alone.messages
    assert (m.status, m.agree, m.content.kind, m.symbols) == ("incomplete", 1, "value2", want[:-1])
    # ... unless the caller asks for single-copy acceptance: then the wrong copy is reported ok
    (m,) = decoder.decode_edges(CHECKED, [cut[n3:]], start_us=0, min_agree=1).messages
    assert (m.status, m.agree, m.content.kind, m.symbols) == ("ok", 1, "value2", want[:-1])


def _receiver_led_messages(edges):
    ev = render([edges], [LED], seed=3)
    rx = Receiver(CHECKED, ReceiverConfig())
    return rx.feed(ev) + rx.flush()


def test_the_receiver_never_reports_the_truncated_copy_ok():
    want, e = _transmission_edges(CHECKED, VALUE)
    cut = e[:-2]
    msgs = _receiver_led_messages(cut)
    ok = [m for m in msgs if m.status == "ok"]
    assert ok and all(m.symbols == want for m in ok), [(m.kind, m.status, m.symbols) for m in msgs]
    n3 = sum(sent_counts(CHECKED, want)) * 4
    msgs = _receiver_led_messages(cut[n3:])  # copy 3 alone: one copy never makes an ok message
    assert [m.status for m in msgs if m.symbols == want[:-1]] == ["incomplete"]
    assert not [m for m in msgs if m.status == "ok"]
