"""Unavailable values on the bridge's path (issue 15, SPEC Sect. 3): MAVLink "unknown" sentinels give
no reading; a mode-2 axis without a value goes out as NaN in SEND_VALUE3 and its LED stays dark, the
same transmission on the timeline path (``--sim``) and through the transmitter's host link (the
Python stand-in here, the firmware in tests/firmware/native/hostlink_golden.h)."""

from __future__ import annotations

import math
import types

import pytest

from _bridgehelpers import CB
from npulse.host.bridge.encode import command_for, transmission_for
from npulse.host.bridge.fields import parse_fields
from npulse.host.bridge.schedule import EventConfig, schedule
from npulse.host.bridge.standin import StandIn
from npulse.host.telemetry import Reading, readings
from npulse.protocol.hostlink import Cmd, FrameReader, Result, encode_frame

NO_EVENTS = EventConfig(low_battery_v=None, low_battery_pct=None, link_timeout_s=None)


def msg(mtype, **fields):
    m = types.SimpleNamespace(**fields)
    m.get_type = lambda: mtype
    m._timestamp = 1.0
    return m


def test_battery_sentinels_give_no_reading():
    # the real ArduSub log: SYS_STATUS current 42 cA, battery_remaining -1 in every message
    got = list(readings(msg("SYS_STATUS", voltage_battery=16220, current_battery=-1, battery_remaining=-1)))
    assert [(r.axis, r.value) for r in got] == [("x", pytest.approx(16.22))]
    got = list(readings(msg("BATTERY_STATUS", voltages=[65535] * 10, current_battery=-1, battery_remaining=-1)))
    assert got == []
    got = list(readings(msg("BATTERY_STATUS", voltages=[16000] + [65535] * 9, current_battery=250,
                            battery_remaining=55)))
    assert [(r.axis, round(r.value, 6)) for r in got] == [("x", 16.0), ("y", 2.5), ("z", 55.0)]


def test_battery_status_as_the_firmware_reads_it():
    """Cells summed (per-cell reports and the pack in cell 0 alike), voltages_ext cells that are
    not 0 added, battery id 0 only (tests/firmware/native/test_telemetry.cpp has the same numbers)."""
    cells = [4100, 4050, 4000] + [65535] * 7
    got = list(readings(msg("BATTERY_STATUS", id=0, voltages=cells, voltages_ext=[0, 0, 0, 0],
                            current_battery=2000, battery_remaining=55)))
    assert [(r.axis, round(r.value, 6)) for r in got] == [("x", 12.15), ("y", 20.0), ("z", 55.0)]
    got = list(readings(msg("BATTERY_STATUS", id=0, voltages=[4000] * 10, voltages_ext=[4000, 3900, 0, 65535],
                            current_battery=-1, battery_remaining=-1)))
    assert [(r.axis, round(r.value, 6)) for r in got] == [("x", 47.9)]
    assert list(readings(msg("BATTERY_STATUS", id=1, voltages=cells, current_battery=100,
                             battery_remaining=40))) == []


def test_battery_status_preferred_over_sys_status():
    """While BATTERY_STATUS is fresh it feeds the battery channels, not SYS_STATUS (the firmware's
    rule: BATTERY_STATUS id 0 wins while it is at most 3 s old)."""
    chans = parse_fields(CB, ["battery.voltage"])
    inputs = []
    for k in range(30):
        inputs.append(Reading(0.1 * k, "SYS_STATUS", "battery", "x", 11.0))
        inputs.append(Reading(0.1 * k + 0.05, "BATTERY_STATUS", "battery", "x", 12.15))
    out = schedule(inputs, chans, mode=1, period_s=1.0, events=NO_EVENTS, first_delay_s=0.5)
    assert out and {v.value for p in out for v in p.values} == {12.15}


def test_mode2_dark_axis_same_on_both_paths():
    chans = parse_fields(CB, ["battery"])
    inputs = [Reading(0.1 * k, "SYS_STATUS", "battery", "x", 12.5) for k in range(30)]
    out = schedule(inputs, chans, mode=2, period_s=1.0, events=NO_EVENTS, first_delay_s=0.5)
    assert out and all([v.axis for v in p.values] == ["x"] for p in out)
    p = out[0]
    cmd, body = command_for(CB, p)
    assert cmd == Cmd.SEND_VALUE3 and math.isnan(body["y"]) and math.isnan(body["z"])
    tr = transmission_for(CB, p)
    assert tr.per_led[1] == () and tr.per_led[2] == () and tr.per_led[0] and tr.per_led[3]
    # the transmitter (stand-in) accepts it and sends exactly that
    s = StandIn(CB, clock=lambda: 0.0)
    replies = FrameReader().feed(s.feed(encode_frame(cmd, 1, **body)))
    assert [(f.type, f.body["result"]) for f in replies] == [(Cmd.ACK, Result.OK)]
    assert s.accepted[-1].transmission.per_led == tr.per_led


@pytest.mark.parametrize("x, y, z, result", [
    (math.nan, math.nan, math.nan, Result.BAD_VALUE),   # nothing to send
    (1.0, math.inf, math.nan, Result.BAD_VALUE),        # inf is not "unavailable"
    (math.nan, 2.0, math.nan, Result.OK),
])
def test_standin_send_value3_nan_rule(x, y, z, result):
    s = StandIn(CB, clock=lambda: 0.0)
    replies = FrameReader().feed(s.feed(encode_frame(Cmd.SEND_VALUE3, 3, sensor=1, x=x, y=y, z=z)))
    assert replies[-1].body["result"] == result
