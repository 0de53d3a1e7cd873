"""MAVLink 2 out that ground stations show: standard messages, identity, LANDING_TARGET; MAVProxy as consumer."""

from __future__ import annotations

import json
import math
import os
import queue
import shutil
import subprocess
import sys
import threading
import time

import pytest

from _livehelpers import PAPER90_YAML, make_scene, npulse
from _bridgehelpers import MavListener
from npulse.host.ground.publish import GroundOutError, GroundPublisher
from npulse.host.ground.relay import Item


def _value(sensor, axis, v, t=1_000_000):
    return Item(t, t - 500_000, "value", f"{sensor[:4].upper()}_{axis.upper()}", v, sensor, axis)


def _publish(items, **kw):
    gcs = MavListener()
    try:
        pub = GroundPublisher(f"udpout:127.0.0.1:{gcs.port}", **kw)
        pub.stream_time(0)
        for it in items:
            pub.publish(it) if isinstance(it, Item) else it(pub)
        pub.close()
        return gcs.pump(), pub
    finally:
        gcs.close()


def test_standard_messages_only_from_received_values():
    items = [_value("attitude", "x", 0.1), _value("attitude", "y", -0.2), _value("attitude", "z", 1.5),
             _value("battery", "x", 16.25), _value("battery", "z", 87.0),
             _value("gyroscope", "x", 0.01), _value("gyroscope", "y", 0.02), _value("gyroscope", "z", -0.03),
             _value("accelerometer", "x", 0.5), _value("accelerometer", "y", -0.5), _value("accelerometer", "z", -9.80665),
             _value("magnetometer", "x", 200.0), _value("magnetometer", "y", -100.0), _value("magnetometer", "z", 400.0),
             _value("altitude", "x", 12.5)]
    got, pub = _publish(items)
    types = [m.get_type() for m in got]
    assert types[0] == "HEARTBEAT" and all(m.get_msgbuf()[0] == 0xFD for m in got)
    assert {(m.get_srcSystem(), m.get_srcComponent()) for m in got} == {(1, 191)}
    nvf = [m.name for m in got if m.get_type() == "NAMED_VALUE_FLOAT"]
    # roll and pitch wait for yaw (NVF meanwhile); gyro/accel wait for the magnetometer; altitude has no message
    assert nvf == ["ATTI_X", "ATTI_Y", "GYRO_X", "GYRO_Y", "GYRO_Z", "ACCE_X", "ACCE_Y", "ACCE_Z", "MAGN_X",
                   "MAGN_Y", "ALTI_X"]
    att = [m for m in got if m.get_type() == "ATTITUDE"]
    assert len(att) == 1 and (att[0].roll, att[0].yaw) == pytest.approx((0.1, 1.5))
    assert all(math.isnan(v) for v in (att[0].rollspeed, att[0].pitchspeed, att[0].yawspeed))  # no gyro yet
    bat = [m for m in got if m.get_type() == "BATTERY_STATUS"]
    assert [b.voltages[0] for b in bat] == [16250, 16250] and bat[0].voltages[1] == 0xFFFF
    assert [b.battery_remaining for b in bat] == [-1, 87] and bat[1].current_battery == -1  # never received
    imu = [m for m in got if m.get_type() == "SCALED_IMU"]
    assert len(imu) == 1
    i = imu[0]
    assert (i.xgyro, i.ygyro, i.zgyro) == (10, 20, -30)
    assert (i.xacc, i.yacc, i.zacc) == (51, -51, -1000)  # mG
    assert (i.xmag, i.ymag, i.zmag) == (2000, -1000, 4000)  # mgauss (the codebook sends µT)
    assert pub.summary()["attitude"] == 1 and pub.summary()["named_value_float"] == len(nvf)


def test_landing_target_frame_and_identity_vehicle():
    got, _ = _publish([lambda p: p.landing_target(2_000_000, (0.5, -0.25, 4.0)),
                       lambda p: p.vision_position(2_000_000, (1, 2, 3), (0.1, 0.2, 0.3))],
                      identity="vehicle", sysid=7)
    hb = [m for m in got if m.get_type() == "HEARTBEAT"][0]
    assert (hb.get_srcSystem(), hb.get_srcComponent(), hb.type, hb.autopilot) == (7, 1, 2, 0)
    lt = [m for m in got if m.get_type() == "LANDING_TARGET"][0]
    assert lt.frame == 12 and lt.position_valid == 1 and lt.time_usec == 2_000_000  # MAV_FRAME_BODY_FRD
    assert (lt.angle_x, lt.angle_y) == pytest.approx((math.atan2(0.5, 4.0), math.atan2(-0.25, 4.0)))
    assert lt.distance == pytest.approx(math.sqrt(0.25 + 0.0625 + 16))
    assert (lt.x, lt.y, lt.z) == pytest.approx((0.25, 0.5, 4.0))  # FRD of a down-looking camera
    vp = [m for m in got if m.get_type() == "VISION_POSITION_ESTIMATE"][0]
    assert (vp.x, vp.y, vp.z) == (1, 2, 3)


def test_mavlink1_and_bad_identity():
    got, _ = _publish([_value("altitude", "x", 3.0)], version=1)
    assert got and all(m.get_msgbuf()[0] == 0xFE for m in got)
    with pytest.raises(GroundOutError):
        GroundPublisher("udpout:127.0.0.1:9", identity="drone")
    with pytest.raises(GroundOutError):
        GroundPublisher("udpout:127.0.0.1:9", sysid=0)


@pytest.fixture(scope="module")
def mode2_scene(tmp_path_factory):
    sent, ev, path = make_scene(tmp_path_factory.mktemp("m2"), mode=2, duration="7", extra=())
    return sent, path


def _att_expected(sent):
    vals = {v["name"]: v["expected"] for t in sent["transmissions"] for v in t["values"]}
    return [vals[n] for n in ("ATT_ROLL", "ATT_PITCH", "ATT_YAW")] if "ATT_ROLL" in vals else None


def test_receive_mode2_attitude_as_ATTITUDE(mode2_scene):
    sent, path = mode2_scene
    want = _att_expected(sent)
    assert want is not None
    gcs = MavListener()
    try:
        rc, so, se = npulse(["receive", path, "--codebook", PAPER90_YAML, "--mavlink-out",
                             f"udpout:127.0.0.1:{gcs.port}", "-q", "--json"])
        assert rc == 0, se
        got = gcs.pump()
    finally:
        gcs.close()
    att = [m for m in got if m.get_type() == "ATTITUDE"]
    assert len(att) >= 1
    assert (att[0].roll, att[0].pitch, att[0].yaw) == pytest.approx(want, rel=1e-6, abs=1e-7)
    # attitude values go as NAMED_VALUE_FLOAT only until the first complete roll/pitch/yaw set
    first = got.index(att[0])
    assert not [m for m in got[first:] if m.get_type() == "NAMED_VALUE_FLOAT" and m.name.startswith("ATT_")]
    summary = json.loads(so.splitlines()[-1])
    assert summary["mavlink"]["attitude"] == len(att) and summary["mavlink"]["mavlink_version"] == 2
    assert summary["latency"]["n"] >= 1 and summary["latency"]["median_us"] > 0


def _lines(stream, q):
    for line in iter(stream.readline, ""):
        q.put(line)
    q.put(None)


def _wait_line(q, pred, timeout=60.0):
    end = time.monotonic() + timeout
    seen = []
    while time.monotonic() < end:
        try:
            line = q.get(timeout=0.5)
        except queue.Empty:
            continue
        if line is None:
            break
        seen.append(line)
        if pred(line):
            return line, seen
    return None, seen


def test_mavproxy_shows_the_decoded_attitude(mode2_scene):
    exe = shutil.which("mavproxy.py") or os.path.join(os.path.dirname(sys.executable), "mavproxy.py")
    if not os.path.exists(exe):
        pytest.skip("MAVProxy is not installed (extra 'gcs')")
    sent, path = mode2_scene
    want = _att_expected(sent)
    from _bridgehelpers import free_udp_port

    port = free_udp_port()
    p = subprocess.Popen([sys.executable, exe, f"--master=udpin:127.0.0.1:{port}", "--nodtr", "--no-state",
                          "--target-system=1", "--cmd=set heartbeat 0"], stdin=subprocess.PIPE,
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                         env={**os.environ, "PYTHONUNBUFFERED": "1"})
    q: queue.Queue = queue.Queue()
    threading.Thread(target=_lines, args=(p.stdout, q), daemon=True).start()
    try:
        line, seen = _wait_line(q, lambda s: "Waiting for heartbeat" in s)
        assert line, "".join(seen)
        rc, so, se = npulse(["receive", path, "--codebook", PAPER90_YAML, "--mavlink-out", f"udpout:127.0.0.1:{port}",
                             "-q"])
        assert rc == 0, se
        p.stdin.write("status ATTITUDE\n")
        p.stdin.flush()
        line, seen = _wait_line(q, lambda s: "ATTITUDE {" in s)
        assert line, "".join(seen)
    finally:
        try:
            p.stdin.write("exit\n")
            p.stdin.flush()
        except OSError:
            pass
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()
    fields = dict(kv.split(" : ") for kv in line.split("{", 1)[1].rstrip("}\n").split(", "))
    # MAVProxy holds the LAST ATTITUDE: the last attitude reading sent
    last = [t for t in sent["transmissions"] if any(v["name"] == "ATT_ROLL" for v in t["values"])][-1]
    lv = {v["name"]: v["expected"] for v in last["values"]}
    assert float(fields["roll"]) == pytest.approx(lv["ATT_ROLL"], rel=1e-6, abs=1e-7)
    assert float(fields["yaw"]) == pytest.approx(lv["ATT_YAW"], rel=1e-6, abs=1e-7)
    assert want is not None
