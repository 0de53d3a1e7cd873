"""Replay of the real ArduSub log through the bridge (--fast, --sim), garbage and truncated
MAVLink frames, and decoded values equal to the originals within float5 precision."""

from __future__ import annotations

import json
import random

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from _bridgehelpers import BATTERY_TLOG, CB, REAL_TLOG, run_cli
from npulse.host.bridge.encode import expected_value, transmission_for
from npulse.host.bridge.errors import BridgeError
from npulse.host.bridge.schedule import Planned, SourceValue
from npulse.host.bridge.simout import plan_timeline
from npulse.host.bridge.source import MavlinkSource
from npulse.host.telemetry import Reading
from npulse.protocol import float5
from npulse.protocol.decoder import decode_edges, vote_across_leds
from npulse.protocol.timeline import read_edges_csv


def _decoded(tl_edges, mode: int):
    res = decode_edges(CB, tl_edges)
    msgs = res.messages
    if mode == 1:
        return vote_across_leds(CB, msgs)
    return msgs


def _assert_close(decoded: float, original: float) -> None:
    # float5 keeps 3 significant digits: |decode(encode(x)) - x| <= half a unit of the last digit
    # (of the float32 value sent on the wire; the f32 rounding itself is ~1e-7 relative)
    x = float(np.float32(original))
    assert abs(decoded - x) <= float5.half_unit(x) * (1 + 1e-9) + 1e-12
    assert abs(decoded - original) <= float5.half_unit(x) + abs(original) * 1e-6


@pytest.fixture(scope="module")
def replay_mode1(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim1")
    rc, so, se = run_cli(["bridge", "--mavlink", REAL_TLOG, "--fast", "--duration", "40", "--sim", out,
                          "--low-battery-v", "16.3", "--json"])
    return rc, so, se, out


def test_replay_real_log_fast_mode1(replay_mode1):
    rc, so, se, out = replay_mode1
    assert rc == 0, se
    lines = [json.loads(x) for x in so.splitlines()]
    summary = lines[-1]
    assert summary["summary"] and not summary["interrupted"]
    assert summary["mavlink"]["messages"] > 5000 and summary["mavlink"]["bad"] >= 1  # the log's unparseable frames
    assert summary["mavlink"]["heartbeats"] >= 35 and summary["mavlink"]["other_heartbeats"] > 0
    sent = json.loads((out / "sent.json").read_text())
    trs = sent["transmissions"]
    assert 12 <= len(trs) <= 14  # 40 s, first slot after 1 s, then every 3 s
    assert sent["fingerprint"] == CB.fingerprint and sent["mode"] == 1
    assert [t["requested_us"] for t in trs] == [3_000_000 * k for k in range(len(trs))]
    assert any(t["kind"] == "predefined" and t["text"] == "Low battery" for t in trs)  # the log runs at 16.23 V and below
    fields = [t["values"][0]["channel"] for t in trs if t["kind"] == "value1"]
    assert fields[:4] == ["attitude.roll", "attitude.pitch", "attitude.yaw", "gyroscope.x"]


def test_replay_timeline_decodes_to_the_original_values(replay_mode1):
    _, _, _, out = replay_mode1
    sent = json.loads((out / "sent.json").read_text())
    edges = read_edges_csv(out / "timeline.csv", CB.link.leds)
    voted = _decoded(edges, 1)
    assert len(voted) == len(sent["transmissions"])
    for m, t in zip(voted, sent["transmissions"]):
        assert m.status == "ok" and abs(m.start_us - t["start_us"]) == 0
        if t["kind"] == "predefined":
            assert m.content.kind == "predefined" and m.content.text == t["text"]
            continue
        v = t["values"][0]
        assert (m.content.sensor, m.content.axis) == (v["sensor"], v["axis"])
        assert m.content.value == v["expected"]
        _assert_close(m.content.value, v["value"])


def test_replay_mode2_fields_and_decode(tmp_path):
    rc, so, se = run_cli(["bridge", "--mavlink", REAL_TLOG, "--fast", "--duration", "16", "--mode", "2",
                          "--fields", "attitude,RAW_IMU.xgyro", "accel", "--sim", tmp_path, "-q"])
    assert rc == 0, se
    sent = json.loads((tmp_path / "sent.json").read_text())
    trs = sent["transmissions"]
    assert [t["sensor"] for t in trs] == ["attitude", "gyroscope", "accelerometer", "attitude", "gyroscope"]
    assert {v["msg"] for v in trs[1]["values"]} == {"RAW_IMU"}
    msgs = _decoded(read_edges_csv(tmp_path / "timeline.csv", 4), 2)
    for t in trs:
        got = {m.content.axis: m.content.value for m in msgs if m.start_us == t["start_us"] and
               m.content.kind == "value2"}
        sensor = [m.content.sensor for m in msgs if m.start_us == t["start_us"] and m.content.kind == "sensor"]
        assert sensor == [t["sensor"]]
        for v in t["values"]:
            assert got[v["axis"]] == v["expected"]
            _assert_close(got[v["axis"]], v["value"])


def test_garbage_and_truncated_frames_are_skipped_and_counted(tmp_path):
    data = REAL_TLOG.read_bytes()[:150_000]
    rng = random.Random(7)
    junk = lambda n: bytes(rng.randrange(256) for _ in range(n))  # noqa: E731
    parts, step = [], 10_000
    for i in range(0, len(data), step):
        parts.append(data[i:i + step])
        parts.append(junk(40) + b"\xfe\x21" + junk(5))  # garbage with a MAVLink 1 magic: a bad frame
    bad = b"".join(parts)[:-3]  # and a truncated last frame
    f = tmp_path / "garbled.tlog"
    f.write_bytes(bad)
    rc, so, se = run_cli(["bridge", "--mavlink", f, "--fast", "--sim", tmp_path / "out", "--json", "-q"])
    assert rc == 0, se
    s = json.loads(so.splitlines()[-1])
    clean_src = tmp_path / "clean.tlog"
    clean_src.write_bytes(data)
    rc2, so2, _ = run_cli(["bridge", "--mavlink", clean_src, "--fast", "--sim", tmp_path / "out2", "--json", "-q"])
    c = json.loads(so2.splitlines()[-1])
    assert s["mavlink"]["bad"] > c["mavlink"]["bad"]
    assert s["mavlink"]["messages"] >= 0.97 * c["mavlink"]["messages"]  # little lost besides the garbage
    assert s["sent"] >= c["sent"] - 1 and s["sent"] > 0


def test_battery_fixture_with_trailing_junk():
    src = MavlinkSource.open(str(BATTERY_TLOG), fast=True)
    while not src.eof:  # one frame, no heartbeat: nothing to lock onto, the value is filtered
        assert src.poll() == []
    assert src.stats["filtered"] == 1 and src.stats["locked"] is None
    src = MavlinkSource.open(str(BATTERY_TLOG), fast=True, source=(1, 1))  # the source named
    got = []
    while not src.eof:
        got += src.poll()
    assert src.stats["messages"] == 1 and src.stats["bad"] == 1
    volts = [r for r in got if r.sensor == "battery" and r.axis == "x"]
    assert volts and volts[0].value == pytest.approx(12.587)
    assert [r.value for r in got if r.axis == "z"] == [100.0]


def test_real_time_replay_paces_messages(tmp_path):
    # the first 0.4 s of the log, replayed at the log's pace: takes about 0.4 s of wall time
    import time

    src = MavlinkSource.open(str(REAL_TLOG), fast=False)
    t0 = time.monotonic()
    first = None
    n = 0
    while True:
        for x in src.poll(0.02):
            if isinstance(x, Reading):  # from the first value on (after the autopilot's heartbeat)
                if first is None:
                    first, t0 = x.time_s, time.monotonic()
                n += 1
        if first is not None and src.last_time - first > 0.4:
            break
    wall = time.monotonic() - t0
    src.close()
    assert n > 10 and 0.3 <= wall <= 1.5


def test_unopenable_sources_raise_typed_errors(tmp_path):
    with pytest.raises(BridgeError, match="no such log file"):
        MavlinkSource.open(str(tmp_path / "missing.tlog"))
    with pytest.raises(BridgeError, match="cannot open"):
        MavlinkSource.open("/dev/npulse-no-such-serial:57600")


@settings(max_examples=60, deadline=None)
@given(st.sampled_from([("gyroscope", "x"), ("accelerometer", "z"), ("magnetometer", "y"), ("attitude", "z"),
                        ("battery", "x"), ("altitude", "x")]),
       st.one_of(st.floats(-9.9e9, 9.9e9, allow_nan=False), st.floats(-10, 10, allow_nan=False),
                 st.sampled_from([0.0, 1e-9, -2.5e-7, 0.258, 16.233])),
       st.sampled_from([1, 2]))
def test_values_round_trip_within_float5(sa, value, mode):
    sensor, axis = sa
    if abs(float(np.float32(value))) < 1e-9 and value != 0:
        value = 0.0  # below float5's range: saturates to zero (tested in protocol)
    vals = tuple(SourceValue(sensor, a, value if a == axis else 1.5, "X", 0.0) for a in
                 ((axis,) if mode == 1 else ("x", "y", "z")))
    p = Planned(0, 0.0, "value1" if mode == 1 else "value2", sensor, vals)
    tl, _ = plan_timeline(CB, [p])
    msgs = _decoded(tl.edges, mode)
    got = [m.content.value for m in msgs if m.content.kind.startswith("value") and m.content.axis == axis]
    assert got == [expected_value(value)]
    assert all(m.status == "ok" for m in msgs)
    if abs(value) <= 9.99e9:
        _assert_close(got[0], value)


def test_predefined_event_round_trip():
    p = Planned(0, 0.0, "predefined", text="Telemetry link lost", event="link_lost")
    tr = transmission_for(CB, p)
    assert tr.per_led == (("TELEMETRY_LINK_LOST",),) * 4
    tl, _ = plan_timeline(CB, [p])
    (m,) = _decoded(tl.edges, 1)
    assert m.content.text == "Telemetry link lost"
