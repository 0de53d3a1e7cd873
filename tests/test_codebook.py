"""Codebook loading, the paper's codebook, validation errors with file:line, fingerprints."""

from __future__ import annotations

import re

import pytest
from hypothesis import given, strategies as st

from npulse.protocol.codebook import parse_codebook
from npulse.protocol.errors import CodebookError
from npulse.protocol.optimize import dump_codebook

from protocol_fixtures import PAPER90

REQUIRED_MESSAGES = ["Low battery", "Collision warning", "Target detected", "IMU fault", "Telemetry link lost"]


def test_paper90_is_the_papers_codebook(paper90):
    assert paper90.N == 90
    counts = [s.pulses for s in paper90.symbols]
    assert counts == list(range(1, 91))
    kinds = [s.kind for s in paper90.symbols]
    assert kinds == ["led_id"] * 4 + ["digit"] * 10 + ["message"] * 50 + ["letter"] * 26
    assert [paper90.led_id(k).pulses for k in range(1, 5)] == [1, 2, 3, 4]
    assert [paper90.digit(d).pulses for d in range(10)] == list(range(5, 15))
    assert [paper90.symbol(c).pulses for c in "AZ"] == [65, 90]
    texts = [s.text for s in paper90.symbols if s.kind == "message"]
    for t in REQUIRED_MESSAGES:
        assert t in texts
    L = paper90.link
    assert (L.t_p, L.t_on, L.B, L.redundancy, L.leds) == (2000, 1000, 10000, 3, 4)
    assert L.G > L.B
    assert paper90.sensor(1).name == "gyroscope" and paper90.axis_name(1) == "x"
    assert paper90.modes == (1, 2, 3)


GOOD = PAPER90.read_text()


def _edit(old: str, new: str, count: int = 1) -> str:
    assert old in GOOD, old
    return GOOD.replace(old, new, count)


def _line_of(text: str, needle: str) -> int:
    for i, line in enumerate(text.splitlines(), start=1):
        if needle in line:
            return i
    raise AssertionError(needle)


CASES = [
    ("duplicate name", _edit("{name: B, kind: letter, pulses: 66}", "{name: A, kind: letter, pulses: 66}"),
     "pulses: 66}", "duplicate symbol name 'A'"),
    ("duplicate count", _edit("{name: B, kind: letter, pulses: 66}", "{name: B, kind: letter, pulses: 65}"),
     "{name: B, kind: letter", "duplicate pulse count 65"),
    ("count < 1", _edit("{name: LED_1, kind: led_id, pulses: 1}", "{name: LED_1, kind: led_id, pulses: 0}"),
     "{name: LED_1,", "must be >= 1"),
    ("unknown symbol key", _edit("{name: Z, kind: letter, pulses: 90}", "{name: Z, kind: letter, pulses: 90, colour: red}"),
     "{name: Z,", "unknown key 'colour'"),
    ("unknown top key", GOOD + "extra: 1\n", "extra: 1", "unknown key 'extra'"),
    ("unknown link key", _edit("  leds: 4", "  leds: 4\n  speed: 9"), "speed: 9", "unknown key 'speed'"),
    ("G <= B", _edit("message_gap_periods: 15", "message_gap_periods: 5"), "message_gap_periods", "longer than symbol OFF"),
    ("G_T <= G", _edit("transmission_gap_periods: 50", "transmission_gap_periods: 15"), "transmission_gap_periods", "G_T"),
    ("mode lacks digit", _edit('  - {name: "7", kind: digit, pulses: 12}\n', ""), "modes: [1, 2, 3]", "mode 1 needs digit 7"),
    ("mode 3 lacks LED id", _edit("  - {name: LED_4, kind: led_id, pulses: 4}\n", ""), "modes: [1, 2, 3]", "mode 3 needs LED_4"),
    ("bad kind", _edit("{name: Z, kind: letter", "{name: Z, kind: glyph"), "{name: Z,", "unknown symbol kind"),
    ("duplicate yaml key", _edit("  leds: 4", "  leds: 4\n  leds: 5"), "leds: 5", "duplicate key 'leds'"),
    ("syntax", _edit("axes: {1: x, 2: y, 3: z}", "axes: {1: x, 2: y, 3: z"), None, "YAML syntax error"),
    ("string pulses", _edit("{name: Z, kind: letter, pulses: 90}", "{name: Z, kind: letter, pulses: many}"),
     "{name: Z,", "must be an integer"),
    ("led id beyond P", _edit("  leds: 4", "  leds: 3"), "{name: LED_4,", "LED_1..LED_3"),
    ("on >= period", _edit("pulse_on_us: 1000", "pulse_on_us: 2000"), "pulse_on_us", "must be < pulse_period_us"),
]


@pytest.mark.parametrize("label,text,needle,message", CASES, ids=[c[0] for c in CASES])
def test_validation_names_file_and_line(tmp_path, label, text, needle, message):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(CodebookError) as info:
        parse_codebook(text, str(path))
    err = info.value
    assert message in err.message
    assert str(err).startswith(f"{path}:")
    if needle is not None:
        assert err.line == _line_of(text, needle), str(err)


def test_fingerprint_identifies_content(paper90):
    same = parse_codebook(GOOD.replace('description: "', 'description: "Renamed: '), "x.yaml")
    assert same.fingerprint == paper90.fingerprint
    other = parse_codebook(_edit("redundancy: 3", "redundancy: 2"), "y.yaml")
    assert other.fingerprint != paper90.fingerprint
    assert re.fullmatch(r"[0-9a-f]{16}", paper90.fingerprint)


def test_dump_round_trip(paper90):
    again = parse_codebook(dump_codebook(paper90), "dump.yaml")
    assert again == paper90 and again.fingerprint == paper90.fingerprint


@given(st.data())
def test_mutated_yaml_never_crashes(data):
    """Random edits of a valid codebook: either a valid codebook or a CodebookError with a line."""
    lines = GOOD.splitlines()
    i = data.draw(st.integers(0, len(lines) - 1))
    op = data.draw(st.sampled_from(["delete", "duplicate", "garble", "truncate", "indent"]))
    if op == "delete":
        del lines[i]
    elif op == "duplicate":
        lines.insert(i, lines[i])
    elif op == "garble":
        pos = data.draw(st.integers(0, max(0, len(lines[i]) - 1)))
        ch = data.draw(st.sampled_from(list("{}[]:,'\"#&*!|>%@ \t0x-")))
        lines[i] = lines[i][:pos] + ch + lines[i][pos + 1:]
    elif op == "truncate":
        lines = lines[:i]
    else:
        lines[i] = "   " + lines[i]
    text = "\n".join(lines) + "\n"
    try:
        parse_codebook(text, "fuzz.yaml")
    except CodebookError as err:
        assert str(err).startswith("fuzz.yaml")


@given(st.binary(max_size=300))
def test_random_bytes_are_rejected_cleanly(blob):
    text = blob.decode("utf-8", errors="replace")
    try:
        parse_codebook(text, "noise.yaml")
    except CodebookError:
        pass
