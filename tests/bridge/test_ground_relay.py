"""The ground relay: receiver messages -> what to publish (votes, duplicates, mode-2 pairing)."""

from __future__ import annotations

import pytest

from _bridgehelpers import CB
from npulse.host.ground.names import MAX_NAME, value_name
from npulse.host.ground.relay import CRITICAL, NOTICE, WARNING, Relay, severity_of
from npulse.host.receiver import Message
from npulse.protocol.messages import Content


def msg(t_us, start, end, track, content, kind="led", status="ok", tracks=None):
    return Message(t_us, start, end, track, tracks or ((track,) if track is not None else ()), None, (), content,
                   status, 3, 3, kind=kind)


V1 = Content("value1", 1, sensor="gyroscope", axis="x", value=0.258)
LOW = Content("predefined", text="Low battery")


def test_names_fit_mavlink():
    names = {value_name(CB, s.name, a) for s in CB.sensors for a in "xyz"}
    assert {"GYRO_X", "ACC_Z", "MAG_Y", "ATT_ROLL", "ATT_PITCH", "ATT_YAW", "BATT_VOLT", "BATT_CURR", "BATT_REM",
            "ALT_REL", "ALT_MSL", "ALT_CLIMB"} <= names
    assert all(len(n) <= MAX_NAME for n in names) and len(names) == 18
    assert value_name(CB, None, "y") == "M2_Y"
    assert len(value_name(CB, "averyveryverylongsensor", "x")) <= MAX_NAME


def test_voted_message_replaces_the_per_led_ones():
    r = Relay(CB)
    out = []
    for k in range(4):
        out += r.feed(msg(700_000 + k, 0, 600_000, k, V1))
    out += r.feed(msg(710_000, 0, 600_000, None, V1, kind="voted", tracks=(0, 1, 2, 3)))
    out += r.advance(2_000_000) + r.flush()
    assert [(i.name, i.value, i.source) for i in out] == [("GYRO_X", 0.258, "voted")]
    assert r.stats["covered_by_vote"] == 4


def test_single_track_and_distinct_mode2_offline_messages_published_once_each():
    r = Relay(CB)
    out = r.feed(msg(700_000, 0, 600_000, 0, LOW))  # only one LED seen: no vote comes
    assert out == []
    out += r.advance(700_000 + r.hold_us + 1)
    assert [(i.kind, i.text, i.severity, i.source) for i in out] == [("text", "Low battery", WARNING, "led")]
    # mode 2 offline: a different predefined message per LED; duplicates of the same content collapse
    texts = ["Collision warning", "Target detected", "Target detected", "IMU fault"]
    r2 = Relay(CB)
    got = []
    for k, t in enumerate(texts):
        got += r2.feed(msg(900_000, 0, 800_000, k, Content("predefined", text=t)))
    got += r2.flush()
    assert sorted(i.text for i in got) == ["Collision warning", "IMU fault", "Target detected"]
    assert r2.stats["duplicates"] == 1


def test_mode2_values_pair_with_the_sensor_digit():
    r = Relay(CB)
    out = r.feed(msg(200_000, 10_000, 150_000, 3, Content("sensor", 2, sensor="accelerometer")))
    for k, (a, v) in enumerate([("x", 0.12), ("y", -9.81), ("z", 0.53)]):
        out += r.feed(msg(600_000 + k, 10_000 + 30, 500_000, k, Content("value2", 2, axis=a, value=v)))
    assert [(i.name, i.value, i.source) for i in out] == [("ACC_X", 0.12, "mode2"), ("ACC_Y", -9.81, "mode2"),
                                                          ("ACC_Z", 0.53, "mode2")]
    # a value whose sensor digit never came is published after pair_hold_us as M2_<axis>
    out2 = r.feed(msg(3_600_000, 3_010_000, 3_500_000, 0, Content("value2", 2, axis="x", value=1.0)))
    assert out2 == []
    out2 += r.advance(3_600_000 + r.pair_hold_us + 1)
    assert [(i.name, i.value) for i in out2] == [("M2_X", 1.0)] and r.stats["unpaired_values"] == 1


def test_not_ok_and_non_telemetry_are_counted_not_published():
    r = Relay(CB)
    out = r.feed(msg(1, 0, 1, 0, V1, status="invalid"))
    out += r.feed(msg(2, 0, 1, 0, Content("led_id", 3, led_id=2)))
    out += r.flush()
    assert out == [] and r.stats["not_ok_invalid"] == 1 and r.stats["ignored_led_id"] == 1


@pytest.mark.parametrize("text,sev", [("Low battery", WARNING), ("Telemetry link lost", WARNING),
                                      ("Motor failure", CRITICAL), ("Mission complete", NOTICE)])
def test_severity(text, sev):
    assert severity_of(text) == sev
