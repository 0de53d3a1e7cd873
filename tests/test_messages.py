"""Modes and message structure: what the LEDs send, and how the receiver infers the mode."""

from __future__ import annotations

import pytest

from npulse.protocol import messages
from npulse.protocol.errors import EncodeError
from npulse.protocol.messages import interpret


def test_paper_example_1142581(paper90):
    tr = messages.mode1_value(paper90, "gyroscope", "x", 0.258)
    assert tr.per_led == (tuple("1142581"),) * 4
    c = interpret(paper90, tr.per_led[0])
    assert (c.kind, c.mode, c.sensor, c.axis, c.value) == ("value1", 1, "gyroscope", "x", 0.258)


def test_mode2_layout(paper90):
    tr = messages.mode2_values(paper90, "accelerometer", (1.0, 2.0, 3.0))
    assert [len(m) for m in tr.per_led] == [6, 6, 6, 1]
    kinds = [interpret(paper90, m).kind for m in tr.per_led]
    assert kinds == ["value2", "value2", "value2", "sensor"]
    assert [interpret(paper90, m).axis for m in tr.per_led[:3]] == ["x", "y", "z"]
    assert interpret(paper90, tr.per_led[3]).sensor == "accelerometer"


def test_mode3_and_offline(paper90):
    tr = messages.mode3_ids(paper90)
    assert [interpret(paper90, m).led_id for m in tr.per_led] == [1, 2, 3, 4]
    tr = messages.offline(paper90, ["low BATTERY"])
    assert tr.per_led[0] == ("LOW_BATTERY",)
    assert interpret(paper90, tr.per_led[0]).text == "Low battery"
    tr = messages.offline(paper90, ["Collision warning", "SOS"], mode=2)
    assert tr.per_led == (("COLLISION_WARNING",), tuple("SOS"), (), ())


@pytest.mark.parametrize("names,kind", [(tuple("11425"), "incomplete"), (tuple("114258111"), "invalid"),
                                        (("1", "A"), "invalid"), (tuple("1042581"), "invalid"),
                                        (tuple("0"), "invalid"), (tuple("1102581"), "invalid")])
def test_bad_structures(paper90, names, kind):
    assert interpret(paper90, names).kind == kind


def test_encode_errors(paper90, hello):
    with pytest.raises(EncodeError, match="no sensor"):
        messages.mode1_value(paper90, "thermometer", "x", 1.0)
    with pytest.raises(EncodeError, match="cannot encode mode 1"):
        messages.mode1_value(hello, "gyroscope", "x", 1.0)
    with pytest.raises(EncodeError, match="no symbol for '!'"):
        messages.spell(paper90, "HI!")


def test_offline_refuses_an_led_id(paper90):
    """A lone LED ID symbol is a mode-3 message (SPEC.md Sect. 3, LED IDs): not an offline text."""
    for mode, texts in ((1, ["LED_1"]), (2, ["LED_2", "Low battery"])):
        with pytest.raises(EncodeError, match="mode 3 only"):
            messages.offline(paper90, texts, mode)
    assert messages.offline(paper90, ["A"], 1).per_led[0] == ("A",)  # other symbol names still spell
