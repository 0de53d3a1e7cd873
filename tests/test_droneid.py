"""The transmitter-ID header (SPEC.md, Sect. 1 "Transmitter ID"; issue 13).
Properties: transmissions with a drone ID round-trip through the timeline model and the reference
decoder (symbols and drone, dynamic and fixed); one pulse gained or lost in the header, or the header
exchanged with the next symbol, is always caught; votes never mix drones. Plus validation, the
fingerprint rule and the encoder's refusals.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from npulse.protocol import check, decoder, timeline
from npulse.protocol.codebook import load_codebook, parse_codebook
from npulse.protocol.errors import CodebookError, EncodeError
from npulse.protocol.generated import CODECS

from protocol_fixtures import PAPER90, ROOT
from protocol_strategies import transmissions

DRONES = load_codebook(ROOT / "codebooks" / "paper-90-drones.yaml")
CHECKED = load_codebook(ROOT / "codebooks" / "paper-90-checked.yaml")
PAPER = load_codebook(PAPER90)
Q, D = DRONES.link.check_modulus, DRONES.link.drone_ids
SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def edges_from_counts(counts, start=0):
    L = DRONES.link
    parts, s = [], start
    for p in counts:
        parts.append(timeline.symbol_pulse_edges(s, p, L.t_p, L.t_on))
        s += p * L.t_p + L.B
    return np.concatenate(parts)


def sent_counts(names, drone):
    data = [drone] + [DRONES.symbol(n).pulses for n in names]
    return data + [check.check_count(data, Q)]


@SETTINGS
@given(st.data(), st.integers(1, D), st.sampled_from(["dynamic", "fixed"]))
def test_round_trip_with_drone_id(data, drone, scheme):
    tr = data.draw(transmissions(DRONES))
    tl = timeline.build_timeline(DRONES, [tr], scheme, drone=drone)
    assert {c.drone for c in tl.copies} == {drone} and tl.drone == drone
    res = decoder.decode_edges(DRONES, tl.edges, scheme, start_us=-10**6)
    assert all(c.status == "ok" and c.drone == drone for c in res.copies)
    got = {m.leds[0]: m for m in res.messages}
    for led, names in enumerate(tr.per_led):
        if names:
            assert got[led].status == "ok" and got[led].symbols == tuple(names) and got[led].drone == drone
            assert got[led].agree == DRONES.link.redundancy


@SETTINGS
@given(st.data(), st.integers(1, D))
def test_header_pulse_errors_and_swaps_are_caught(data, drone):
    tr = data.draw(transmissions(DRONES))
    names = data.draw(st.sampled_from([m for m in tr.per_led if m]))
    counts = sent_counts(names, drone)
    one = decoder.decode_edges(DRONES, [edges_from_counts(counts)], start_us=-10**6)
    assert [(c.status, c.drone) for c in one.copies] == [("ok", drone)]
    delta = data.draw(st.sampled_from([-1, 1]))
    bad = [counts[0] + delta] + counts[1:]
    swapped = [counts[1], counts[0]] + counts[2:]
    for wrong in (bad, swapped):
        if wrong[0] < 1 or wrong == counts:
            continue
        res = decoder.decode_edges(DRONES, [edges_from_counts(wrong)], start_us=-10**6)
        assert all(c.status != "ok" for c in res.copies), (counts, wrong)
        assert all(m.status != "ok" for m in res.messages)


def test_another_drone_id_with_a_valid_check_is_another_drone():
    """The header is part of the message: the same symbols from drone 2 decode as drone 2."""
    names = ("1", "1", "4", "2", "5", "8", "1")
    for drone in range(1, D + 1):
        # one copy: ok only when single-copy acceptance is asked for (SPEC.md Sect. 5, min_agree)
        res = decoder.decode_edges(DRONES, [edges_from_counts(sent_counts(names, drone))], start_us=-10**6, min_agree=1)
        assert [(m.status, m.symbols, m.drone) for m in res.messages] == [("ok", names, drone)]


@SETTINGS
@given(st.lists(st.tuples(st.integers(1, D), st.sampled_from(["A", "B"])), min_size=2, max_size=8))
def test_vote_across_leds_never_mixes_drones(per_led):
    """Copies of one time on several LEDs, each from some drone: every voted message comes from LEDs
    whose copies all name its drone."""
    msgs = []
    for led, (drone, word) in enumerate(per_led):
        counts = sent_counts([word], drone)
        res = decoder.decode_edges(DRONES, [edges_from_counts(counts, start=1000)], start_us=-10**6, min_agree=1)
        msgs += [decoder.replace(m, leds=(led,)) for m in res.messages]
    voted = decoder.vote_across_leds(DRONES, msgs)
    for v in voted:
        assert {per_led[led][0] for led in v.leds} == {v.drone}
    assert {v.drone for v in voted} == {d for d, _ in per_led}


def test_encoder_needs_the_drone_id_exactly_where_the_codebook_has_one():
    tr = CODECS["paper-90-drones"].mode3_ids()
    with pytest.raises(EncodeError, match="drone ID"):
        timeline.build_timeline(DRONES, [tr])
    for bad in (0, D + 1, True):
        with pytest.raises(EncodeError, match="1..4"):
            timeline.build_timeline(DRONES, [tr], drone=bad)
    with pytest.raises(EncodeError, match="no transmitter ID"):
        timeline.build_timeline(CHECKED, [CODECS["paper-90-checked"].mode3_ids()], drone=1)
    with pytest.raises(EncodeError, match="ASCII"):
        timeline.build_timeline(DRONES, [tr], "ascii", drone=1)


def test_header_airtime_is_d_pulses_plus_B_per_copy():
    names = ("1", "1", "4", "2", "5", "8", "1")
    # the same codebook without the header (q for every copy; paper-90-checked uses q_d for digits)
    no_ids = dataclasses.replace(DRONES, link=dataclasses.replace(DRONES.link, drone_ids=None))
    base = timeline.message_duration_us(no_ids, names)
    for drone in range(1, D + 1):
        with_id = timeline.message_duration_us(DRONES, names, drone=drone)
        data = [DRONES.symbol(n).pulses for n in names]
        k_old, k_new = check.check_count(data, Q), check.check_count([drone] + data, Q)
        L = DRONES.link
        assert with_id - base == drone * L.t_p + L.B + (k_new - k_old) * L.t_p


def test_fingerprint_covers_drone_ids_only_when_present():
    assert "drone_ids" not in CHECKED.canonical()["link"] and "drone_ids" not in PAPER.canonical()["link"]
    assert DRONES.canonical()["link"]["drone_ids"] == 4
    text = (ROOT / "codebooks" / "paper-90-drones.yaml").read_text()
    assert parse_codebook(text.replace("drone_ids: 4", "drone_ids: 3")).fingerprint != DRONES.fingerprint
    assert CODECS["paper-90-drones"].codebook() == DRONES and CODECS["paper-90-drones"].DRONE_IDS == 4
    assert CODECS["paper-90"].DRONE_IDS is None


@pytest.mark.parametrize("edit, why", [
    (("drone_ids: 4", "drone_ids: 29"), "must be < link.check_modulus"),
    (("drone_ids: 4", "drone_ids: 0"), ">= 1"),
    (("  check_modulus: 29 ", "  # no check "), "needs link.check_modulus"),
])
def test_drone_ids_validation_names_the_line(edit, why):
    text = (ROOT / "codebooks" / "paper-90-drones.yaml").read_text().replace(*edit)
    line = next(i for i, l in enumerate(text.splitlines(), 1) if "drone_ids" in l)
    with pytest.raises(CodebookError, match=why) as exc:
        parse_codebook(text, "d.yaml")
    assert f"d.yaml:{line}" in str(exc.value)


def test_encode_cli_drone(tmp_path, capsys):
    from npulse.host.cli import main

    out = tmp_path / "tl.csv"
    assert main(["encode", "--codebook", "paper-90-drones", "--mode", "1", "--message", "Low battery",
                 "--drone", "3", "--json", "--timeline", str(out)]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["drone"] == 3 and rep["leds"][0]["drone_pulses"] == 3
    assert rep["leds"][0]["check_pulses"] == check.check_count([3, 15], Q)
    edges = timeline.read_edges_csv(out, 4)
    res = decoder.decode_edges(DRONES, edges)
    assert {(m.status, m.drone, m.symbols) for m in res.messages} == {("ok", 3, ("LOW_BATTERY",))}
    assert main(["encode", "--codebook", "paper-90-drones", "--mode", "3"]) != 0
    assert "drone ID" in capsys.readouterr().err


def test_a_copy_that_fails_its_check_names_no_drone():
    counts = sent_counts(["LOW_BATTERY"], 2)
    bad = counts[:-1] + [counts[-1] % Q + 1]  # the check symbol one pulse off
    res = decoder.decode_edges(DRONES, [edges_from_counts(bad)], start_us=-10**6)
    assert [(c.status, c.drone) for c in res.copies] == [("invalid", None)]
    assert [m.drone for m in res.messages] == [None]
