"""``npulse receive``: bridge (--sim) -> rendered events -> receiver -> MAVLink on UDP loopback."""

from __future__ import annotations

import json
import time

import pytest

from _bridgehelpers import CB, PAPER90_YAML, REAL_TLOG, MavListener, render_events, run_cli
from npulse.host.events.open import write_events
from npulse.protocol.timeline import read_edges_csv


def _scene(tmp, mode: int, duration: str, extra=()):
    rc, so, se = run_cli(["bridge", "--mavlink", REAL_TLOG, "--fast", "--duration", duration, "--mode", str(mode),
                          "--sim", tmp, "-q", *extra])
    assert rc == 0, se
    sent = json.loads((tmp / "sent.json").read_text())
    ev = render_events(read_edges_csv(tmp / "timeline.csv", CB.link.leds), seed=3)
    path = tmp / "events.npy"
    write_events(path, ev)
    return sent, path


@pytest.fixture(scope="module")
def mode1_scene(tmp_path_factory):
    return _scene(tmp_path_factory.mktemp("g1"), 1, "9", ["--low-battery-v", "16.3"])


def _expected(sent):
    vals = [(v["name"], v["expected"]) for t in sent["transmissions"] for v in t["values"]]
    texts = [t["text"] for t in sent["transmissions"] if t["kind"] == "predefined"]
    return vals, texts


def test_receive_prints_decoded_telemetry(mode1_scene):
    sent, path = mode1_scene
    rc, so, se = run_cli(["receive", path, "--codebook", PAPER90_YAML, "--json"])
    assert rc == 0, se
    lines = [json.loads(x) for x in so.splitlines()]
    items, summary = lines[:-1], lines[-1]
    vals, texts = _expected(sent)
    assert [(i["name"], i["value"]) for i in items if i["kind"] == "value"] == vals
    assert [i["text"] for i in items if i["kind"] == "text"] == texts == ["Low battery"]
    assert all(i["source"] == "voted" for i in items)
    # an edge's time is estimated from its burst of events (host/receiver/pulses.py): within 100 µs
    got, want = [i["start_us"] for i in items], [t["start_us"] for t in sent["transmissions"]]
    assert len(got) == len(want) and all(abs(a - b) <= 100 for a, b in zip(got, want)), (got, want)
    assert summary["summary"] and summary["published"] == len(sent["transmissions"])


def test_receive_publishes_mavlink_on_udp_loopback(mode1_scene):
    from pymavlink import mavutil

    sent, path = mode1_scene
    gcs = MavListener()  # bound before anything is sent
    try:
        rc, so, se = run_cli(["receive", path, "--codebook", PAPER90_YAML, "--mavlink-out",
                              f"udpout:127.0.0.1:{gcs.port}", "-q", "--sysid", "42", "--named-values", "all"])
        assert rc == 0, se
        got = gcs.pump()
    finally:
        gcs.close()
    assert got and all(m.get_msgbuf()[0] == 0xFD for m in got)  # MAVLink 2 frames
    vals, texts = _expected(sent)
    nvf = [(m.name, m.value) for m in got if m.get_type() == "NAMED_VALUE_FLOAT"]
    assert [n for n, _ in nvf] == [n for n, _ in vals]
    for (n, v), (_, want) in zip(nvf, vals):
        assert v == pytest.approx(want, rel=1e-6)  # float32 on the wire
    st = [m for m in got if m.get_type() == "STATUSTEXT"]
    assert [m.text for m in st] == texts and st[0].severity == mavutil.mavlink.MAV_SEVERITY_WARNING
    hb = [m for m in got if m.get_type() == "HEARTBEAT"]
    span_s = (max(t["end_us"] for t in sent["transmissions"]) + 100_000) / 1e6
    assert span_s - 1 <= len(hb) <= span_s + 2  # one per second of stream time
    assert {(m.get_srcSystem(), m.get_srcComponent()) for m in got} == {(42, 191)}
    assert hb[0].type == mavutil.mavlink.MAV_TYPE_ONBOARD_CONTROLLER
    assert hb[0].autopilot == mavutil.mavlink.MAV_AUTOPILOT_INVALID


def test_receive_mode2_pairs_values_with_their_sensor(tmp_path):
    sent, path = _scene(tmp_path, 2, "7")
    rc, so, se = run_cli(["receive", path, "--codebook", PAPER90_YAML, "--json", "--sysid", "7"])
    assert rc == 0, se
    items = [json.loads(x) for x in so.splitlines()][:-1]
    vals, _ = _expected(sent)
    assert sorted((i["name"], i["value"]) for i in items) == sorted(vals)
    assert len(sent["transmissions"]) >= 2 and {n[:3] for n, _ in vals} >= {"ATT", "GYR"}
    assert all(i["source"] == "mode2" for i in items)


def test_receive_bad_mavlink_out_is_a_typed_error(mode1_scene):
    from npulse.host.ground.publish import GroundOutError

    _, path = mode1_scene
    with pytest.raises(GroundOutError):
        run_cli(["receive", path, "--codebook", PAPER90_YAML, "--mavlink-out", "udpout:127.0.0.1:1", "--sysid", "0"])
