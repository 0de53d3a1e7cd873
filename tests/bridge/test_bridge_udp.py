"""The bridge on a live MAVLink stream: a pymavlink sender on UDP loopback (127.0.0.1 only)."""

from __future__ import annotations

import json
import threading
import time

from _bridgehelpers import free_udp_port, run_cli


def _sender(port: int, stop: threading.Event, hb_until: float, out: dict) -> None:
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=1, source_component=1)
    m = conn.mav
    t0 = time.monotonic()
    k = 0
    try:
        while not stop.is_set() and time.monotonic() - t0 < 8:
            t = time.monotonic() - t0
            if k % 4 == 0 and t < hb_until:
                m.heartbeat_send(mavutil.mavlink.MAV_TYPE_SUBMARINE, mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                 0, 0, 4)
            if k % 4 == 2:  # a ground station's heartbeat: must not count as the vehicle's
                m.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 4)
            m.attitude_send(int(t * 1000), 0.25, -0.5, 1.75, 0.0, 0.0, 0.0)
            volts = 12.0 if t < 1.0 else 10.5
            m.sys_status_send(0, 0, 0, 500, int(volts * 1000), -1, -1, 0, 0, 0, 0, 0, 0)
            conn.write(b"\xfe\x09garbage-not-mavlink\x00\x00")  # junk between frames
            out["sent"] = out.get("sent", 0) + 1
            k += 1
            time.sleep(0.02)
    finally:
        conn.close()


def test_live_udp_bridge_values_and_events(tmp_path):
    port = free_udp_port()
    stop = threading.Event()
    info: dict = {}
    th = threading.Thread(target=_sender, args=(port, stop, 1.0, info), daemon=True)
    try:
        th.start()
        rc, so, se = run_cli(["bridge", "--mavlink", f"udpin:127.0.0.1:{port}", "--period", "0.3", "--duration", "2.8",
                              "--fields", "attitude.roll", "battery.voltage", "--low-battery-v", "11",
                              "--link-timeout", "0.8", "--sim", tmp_path, "--json"])
    finally:
        stop.set()
        th.join(5)
    assert rc == 0, se
    lines = [json.loads(x) for x in so.splitlines()]
    summary = lines[-1]
    assert summary["mavlink"]["bad"] >= 1 and summary["mavlink"]["other_heartbeats"] >= 1
    assert summary["mavlink"]["heartbeats"] >= 3
    sent = json.loads((tmp_path / "sent.json").read_text())["transmissions"]
    texts = [t["text"] for t in sent if t["kind"] == "predefined"]
    assert texts == ["Low battery", "Telemetry link lost"]
    vals = {(v["channel"], v["expected"]) for t in sent for v in t["values"]}
    assert ("attitude.roll", 0.25) in vals and ("battery.voltage", 12.0) in vals
    assert ("battery.voltage", 10.5) in vals
    lost = next(t for t in sent if t["text"] == "Telemetry link lost")
    low = next(t for t in sent if t["text"] == "Low battery")
    assert low["time_s"] < lost["time_s"]
    assert 1.5 <= lost["time_s"] - sent[0]["time_s"] + 0.3 <= 2.6  # heartbeats stop at 1 s, timeout 0.8 s
