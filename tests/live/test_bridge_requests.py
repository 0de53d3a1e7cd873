"""The bridge asks the vehicle for what its fields need (GCS heartbeat, SET_MESSAGE_INTERVAL, fallback
REQUEST_DATA_STREAM), against a pymavlink vehicle stand-in on loopback that streams only on request."""

from __future__ import annotations

import json

import pytest

from _livehelpers import free_udp_port, npulse
from _vehicle import Vehicle


def _bridge(tmp_path, port, fields, duration="3", extra=()):
    rc, so, se = npulse(["bridge", "--mavlink", f"udpin:127.0.0.1:{port}", "--fields", fields, "--duration", duration,
                         "--sim", tmp_path / "sim", "--json", "-q", *extra])
    assert rc == 0, se
    return json.loads(so.splitlines()[-1])


def test_set_message_interval_for_the_needed_fields(tmp_path):
    port = free_udp_port()
    with Vehicle(port, "interval") as v:
        s = _bridge(tmp_path, port, "attitude battery.voltage")
    got = v.received
    hb = [m for m in got if m.get_type() == "HEARTBEAT"]
    assert hb and all(m.type == 6 and m.autopilot == 8 for m in hb)  # MAV_TYPE_GCS, autopilot invalid
    cmds = [m for m in got if m.get_type() == "COMMAND_LONG" and m.command == 511]
    asked = {int(m.param1) for m in cmds}
    assert asked == {30, 1}  # ATTITUDE, SYS_STATUS (battery voltage's first mapped message)
    assert all(m.param2 == 100_000 and (m.target_system, m.target_component) == (1, 1) for m in cmds)
    assert not [m for m in got if m.get_type() == "REQUEST_DATA_STREAM"]
    assert set(v.sent) == {"ATTITUDE", "SYS_STATUS"}  # it streamed only what was asked
    r = s["requests"]
    assert r["state"] == {"ATTITUDE": "interval", "SYS_STATUS": "interval"} and r["acks_accepted"] == 2
    assert s["mavlink"]["readings"] > 0 and r["target"] == [1, 1]


def test_fallback_to_request_data_stream(tmp_path):
    port = free_udp_port()
    with Vehicle(port, "legacy") as v:
        s = _bridge(tmp_path, port, "attitude")
    reqs = [m for m in v.received if m.get_type() == "REQUEST_DATA_STREAM"]
    assert {m.req_stream_id for m in reqs} == {10} and all(m.req_message_rate == 10 and m.start_stop == 1 for m in reqs)
    assert s["requests"]["state"] == {"ATTITUDE": "stream"} and s["requests"]["acks_refused"] == 1
    assert set(v.sent) == {"ATTITUDE"} and s["mavlink"]["readings"] > 0


def test_no_request_asks_for_nothing(tmp_path):
    port = free_udp_port()
    with Vehicle(port, "interval") as v:
        s = _bridge(tmp_path, port, "attitude", duration="2", extra=["--no-request"])
    assert not v.received and not v.sent and "requests" not in s
