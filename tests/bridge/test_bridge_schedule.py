"""The bridge's field selection and its schedule (a pure function of readings and period)."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings, strategies as st

from _bridgehelpers import CB
from npulse.host.bridge.errors import FieldSpecError
from npulse.host.bridge.fields import Channel, DEFAULT_FIELDS, parse_fields
from npulse.host.bridge.schedule import (LINK_LOST, LOW_BATTERY, EventConfig, Heartbeat, Scheduler, Tick,
                                         schedule)
from npulse.host.telemetry import Reading

NO_EVENTS = EventConfig(low_battery_v=None, low_battery_pct=None, link_timeout_s=None)


def R(t, msg, sensor, axis, value):
    return Reading(t, msg, sensor, axis, value)


def att(t, r=0.1, p=0.2, y=0.3):
    return [R(t, "ATTITUDE", "attitude", "x", r), R(t, "ATTITUDE", "attitude", "y", p),
            R(t, "ATTITUDE", "attitude", "z", y)]


# -- fields ---------------------------------------------------------------------------------------

def test_default_fields_are_the_issue_list():
    chans = parse_fields(CB, None)
    keys = [c.key for c in chans]
    assert keys[:3] == [("attitude", "x"), ("attitude", "y"), ("attitude", "z")]
    assert ("battery", "x") in keys and ("battery", "z") in keys and ("battery", "y") not in keys
    assert ("altitude", "x") in keys and ("altitude", "y") not in keys
    assert len(keys) == 3 * 4 + 3
    assert parse_fields(CB, ["all"]) == chans == parse_fields(CB, [",".join(DEFAULT_FIELDS)])


@pytest.mark.parametrize("spec,want", [
    ("attitude.roll", [Channel("attitude", "x")]),
    ("ATT.yaw", [Channel("attitude", "z")]),
    ("gyro.y", [Channel("gyroscope", "y")]),
    ("battery.remaining", [Channel("battery", "z")]),
    ("altitude.relative", [Channel("altitude", "x")]),
    ("RAW_IMU.xgyro", [Channel("gyroscope", "x", ("RAW_IMU",))]),
    ("GLOBAL_POSITION_INT.relative_alt", [Channel("altitude", "x", ("GLOBAL_POSITION_INT",))]),
    ("battery_status.voltages", [Channel("battery", "x", ("BATTERY_STATUS",))]),
])
def test_field_specs(spec, want):
    assert parse_fields(CB, [spec]) == want


def test_field_merge_and_message_restriction():
    chans = parse_fields(CB, ["SCALED_IMU2.xgyro", "RAW_IMU.xgyro", "accel.x"])
    assert chans == [Channel("gyroscope", "x", ("SCALED_IMU2", "RAW_IMU")), Channel("accelerometer", "x")]
    assert parse_fields(CB, ["RAW_IMU.xgyro gyro.x"]) == [Channel("gyroscope", "x")]
    assert len(parse_fields(CB, ["SCALED_IMU2"])) == 9


@pytest.mark.parametrize("spec", ["nonsense", "attitude.w", "RAW_IMU.nofield", "battery.temperature"])
def test_bad_field_specs_raise_typed_errors(spec):
    with pytest.raises(FieldSpecError, match="--fields"):
        parse_fields(CB, [spec])


# -- schedule -------------------------------------------------------------------------------------

def test_mode1_round_robin_one_message_per_period():
    chans = parse_fields(CB, ["attitude"])
    inputs = [r for k in range(100) for r in att(k / 10, r=k, p=k, y=k)]  # 10 s of ATTITUDE at 10 Hz
    out = schedule(inputs, chans, mode=1, period_s=3.0, events=NO_EVENTS)
    assert [p.slot for p in out] == [0, 1, 2]
    assert [p.time_s for p in out] == pytest.approx([1.0, 4.0, 7.0])
    assert [p.values[0].axis for p in out] == ["x", "y", "z"]
    # the latest value at or before the slot's time
    assert [p.values[0].value for p in out] == [10, 40, 70]
    assert all(p.kind == "value1" for p in out)


def test_mode2_unavailable_axes_dark_and_sensors_without_data_skipped():
    """SPEC Sect. 3 "Unavailable values": a sensor with some axes sends them, the others dark; a
    sensor without any value (gyro here) is passed over."""
    chans = parse_fields(CB, ["gyro", "attitude", "battery"])
    inputs = []
    for k in range(60):
        t = 0.1 * k
        inputs += att(t)
        inputs.append(R(t, "SYS_STATUS", "battery", "x", 12.0))  # no y, z (unknown current, remaining)
    out = schedule(inputs, chans, mode=2, period_s=1.0, events=NO_EVENTS, first_delay_s=0.5)
    assert out and all(p.kind == "value2" and p.sensor in ("attitude", "battery") for p in out)
    assert [p.sensor for p in out[:4]] == ["attitude", "battery"] * 2
    assert [v.axis for v in out[0].values] == ["x", "y", "z"]
    assert [v.axis for v in out[1].values] == ["x"]


def test_source_priority_and_staleness():
    ch = [Channel("gyroscope", "x")]
    inputs = []
    for k in range(40):
        t = 0.25 * k
        inputs.append(R(t, "SCALED_IMU2", "gyroscope", "x", 2.0))
        if t < 3:
            inputs.append(R(t, "RAW_IMU", "gyroscope", "x", 1.0))
    out = schedule(inputs, ch, 1, 2.0, NO_EVENTS)
    vals = [(p.time_s, p.values[0].msg) for p in out]
    # RAW_IMU comes first in FIELDS order while fresh; once stale (> max(2 s, 2 periods)) SCALED_IMU2
    assert vals[0][1] == "RAW_IMU" and vals[-1][1] == "SCALED_IMU2"
    only2 = schedule(inputs, [Channel("gyroscope", "x", ("SCALED_IMU2",))], 1, 2.0, NO_EVENTS)
    assert {p.values[0].msg for p in only2} == {"SCALED_IMU2"}


def test_low_battery_event_once_with_hysteresis():
    ev = EventConfig(low_battery_v=14.0, low_battery_pct=None, link_timeout_s=None)
    volts = [15.0, 14.5, 13.9, 13.8, 14.1, 13.9, 14.3, 13.5]  # dips below 14.0 twice after re-arm at >= 14.2
    inputs = []
    for k, v in enumerate(volts):
        inputs += att(3.0 * k)
        inputs.append(R(3.0 * k, "SYS_STATUS", "battery", "x", v))
    out = schedule(inputs, parse_fields(CB, ["attitude"]), 1, 3.0, ev, end_s=30)
    lows = [p for p in out if p.kind == "predefined"]
    assert [p.text for p in lows] == [LOW_BATTERY, LOW_BATTERY]
    assert all(p.event == "low_battery" for p in lows)
    # remaining-percentage threshold, -1 (unknown) ignored
    ev2 = EventConfig(low_battery_v=None, low_battery_pct=20, link_timeout_s=None)
    inp = [R(0, "SYS_STATUS", "battery", "z", -1), R(1, "SYS_STATUS", "battery", "z", 50),
           R(2, "SYS_STATUS", "battery", "z", 19), R(3, "SYS_STATUS", "battery", "z", 18)]
    out2 = schedule(inp, [Channel("battery", "z")], 1, 1.0, ev2, end_s=10)
    assert [p.text for p in out2 if p.kind == "predefined"] == [LOW_BATTERY]


def test_link_lost_after_timeout_and_rearmed_by_heartbeat():
    ev = EventConfig(low_battery_v=None, low_battery_pct=None, link_timeout_s=3.0)
    chans = parse_fields(CB, ["attitude"])
    inputs = [Heartbeat(0.0), Heartbeat(1.0), Heartbeat(2.0)] + att(2.0)
    inputs += [Tick(t / 10) for t in range(21, 80)]  # silent from 2 s to 8 s
    inputs += [x for k in range(8, 20) for x in (Heartbeat(k), Tick(k + 0.5))]  # back, until 19 s
    out = schedule(inputs, chans, 1, 1.0, ev)
    lost = [p for p in out if p.text == LINK_LOST]
    assert len(lost) == 1 and 5.0 <= lost[0].time_s <= 6.0  # deadline 2 + 3 s, sent in the next slot
    assert lost[0].event == "link_lost" and lost[0].kind == "predefined"
    # silent again after 19 s: re-armed by the heartbeats, so a second one
    again = schedule(inputs + [Tick(25.0)], chans, 1, 1.0, ev)
    assert len([p for p in again if p.text == LINK_LOST]) == 2
    # no heartbeat at all is a lost link too (GCS heartbeats are filtered upstream, in source.py)
    out3 = schedule(att(0) + [Tick(5.0)], chans, 1, 1.0, ev)
    assert [p.text for p in out3 if p.kind == "predefined"] == [LINK_LOST]


def test_gap_skips_missed_slots():
    s = Scheduler(parse_fields(CB, ["attitude"]), 1, 1.0, NO_EVENTS)
    out = []
    for r in att(0.0) + att(100.0):
        out += s.push(r)
    assert len(out) == 1  # one slot fired (at 99 s, data of t=0), not 99 stale ones
    assert s.stats.slots_missed == 98 and out[0].slot == 98
    out += s.push(Tick(100.5))
    assert len(out) == 2 and out[-1].values[0].time_s == 100.0


def test_non_finite_values_are_ignored():
    s = Scheduler([Channel("attitude", "x")], 1, 1.0, NO_EVENTS)
    out = []
    for r in [R(0, "ATTITUDE", "attitude", "x", math.nan), R(0.5, "ATTITUDE", "attitude", "x", math.inf),
              Tick(5)]:
        out += s.push(r)
    assert out == [] and s.stats.nonfinite == 2 and s.stats.slots_empty >= 1


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(0, 60), st.sampled_from(["x", "y", "z"]), st.floats(-1e3, 1e3)),
                min_size=1, max_size=80),
       st.sampled_from([0.5, 1.0, 3.0]), st.sampled_from([1, 2]))
def test_schedule_invariants(raw, period, mode):
    inputs = [R(t, "ATTITUDE", "attitude", a, v) for t, a, v in sorted(raw)]
    out = schedule(inputs, parse_fields(CB, ["attitude"]), mode, period, NO_EVENTS)
    slots = [p.slot for p in out]
    assert slots == sorted(set(slots))  # at most one message per slot, in order
    t0 = inputs[0].time_s
    for p in out:
        assert p.time_s == pytest.approx(t0 + min(1.0, period) + p.slot * period)
        assert p.time_s < inputs[-1].time_s
        for v in p.values:
            assert v.time_s <= p.time_s  # never a value from the future
    # deterministic: a pure function of its inputs
    assert schedule(inputs, parse_fields(CB, ["attitude"]), mode, period, NO_EVENTS) == out
