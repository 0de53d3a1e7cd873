"""Mode-3 pose -> LANDING_TARGET / VISION_POSITION_ESTIMATE over MAVLink 2 (pymavlink listener on loopback)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from _livehelpers import npulse
from _bridgehelpers import MavListener

KITE = Path(__file__).resolve().parents[2] / "codebooks" / "layouts" / "uav-kite.yaml"


def test_pose_as_landing_target(tmp_path):
    from npulse.host.sim import write_simulation

    raw = tmp_path / "m3.raw"
    write_simulation("uav-mode3", seed=7, duration_s=0.35, out_raw=raw)
    gcs = MavListener()
    try:
        rc, so, se = npulse(["pose", raw, "--layout", KITE, "--json", "--mavlink-out", f"udpout:127.0.0.1:{gcs.port}",
                             "--vision-position"])
        assert rc == 0, se
        got = gcs.pump()
    finally:
        gcs.close()
    good = [json.loads(s) for s in so.splitlines()[:-1]]
    good = [p for p in good if "position_m" in p]
    assert len(good) >= 2
    lt = [m for m in got if m.get_type() == "LANDING_TARGET"]
    vp = [m for m in got if m.get_type() == "VISION_POSITION_ESTIMATE"]
    assert len(lt) == len(vp) == len(good)
    for m, p in zip(lt, good):
        x, y, z = p["position_m"]
        assert m.time_usec == p["t_us"] and m.frame == 12  # MAV_FRAME_BODY_FRD
        assert m.distance == pytest.approx(math.sqrt(x * x + y * y + z * z), rel=1e-3)
        assert m.angle_x == pytest.approx(math.atan2(x, z), abs=1e-3)
        assert (m.x, m.y, m.z) == pytest.approx((-y, x, z), abs=1e-3)
    for m, p in zip(vp, good):
        assert m.yaw == pytest.approx(math.radians(p["yaw_deg"]), abs=1e-3)
