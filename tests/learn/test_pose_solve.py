import math
from pathlib import Path

import numpy as np
import pytest

from npulse.host.pose.camera import camera_from_dict, load_camera
from npulse.host.pose.errors import PoseError
from npulse.host.pose.layout import load_layout
from npulse.host.pose.solve import R_LEVEL, angles_deg, solve
from npulse.host.sim.scene import rot_x, rot_y, rot_z

ROOT = Path(__file__).resolve().parents[2]
KITE = load_layout(ROOT / "codebooks" / "layouts" / "uav-kite.yaml")
CAM = camera_from_dict({"f_px": 3292.18, "cx": 639.5, "cy": 359.5, "k1": -0.02, "k2": 0.0})


def pose(yaw_deg, pitch_deg=1.5, roll_deg=-2.0, t=(0.4, -0.3, 20.0)):
    R = R_LEVEL @ rot_z(math.radians(yaw_deg)) @ rot_y(math.radians(pitch_deg)) @ rot_x(math.radians(roll_deg))
    return R, np.array(t, dtype=float)


def image(R, t, ids=(1, 2, 3, 4), noise=0.0, rng=None):
    uv = CAM.project(R, t, KITE.points_of(ids))
    if noise:
        uv = uv + rng.normal(0, noise, uv.shape)
    return uv


def test_angles_convention():
    R, _ = pose(37.0, 2.0, -3.0)
    r, p, y = angles_deg(R)
    assert (r, p, y) == pytest.approx((-3.0, 2.0, 37.0), abs=1e-9)


@pytest.mark.parametrize("yaw", [-150.0, -20.0, 0.0, 75.0, 159.4])
def test_four_leds_recover_yaw_and_altitude(yaw):
    R, t = pose(yaw)
    p = solve(KITE, (1, 2, 3, 4), image(R, t), CAM)
    assert p.good and p.method.startswith("ippe")
    assert abs(((p.angles()[2] - yaw) + 180) % 360 - 180) < 0.05
    assert p.t[2] == pytest.approx(20.0, rel=1e-3)
    assert p.reproj_px < 0.05


def test_noisy_positions_meet_the_targets():
    rng = np.random.default_rng(3)
    yaw_err, alt_err = [], []
    prev = None
    for k in range(40):
        R, t = pose(10.0 + k, t=(0.1, 0.2, 25.0))
        p = solve(KITE, (1, 2, 3, 4), image(R, t, noise=0.2, rng=rng), CAM, t_us=k, prev=prev)
        assert p.good
        prev = p
        yaw_err.append(abs(p.angles()[2] - (10.0 + k)))
        alt_err.append(abs(p.t[2] - 25.0) / 25.0)
    assert np.median(yaw_err) < 1.0
    assert np.median(alt_err) < 0.02


def test_both_ippe_solutions_are_kept():
    R, t = pose(30.0, pitch_deg=8.0, roll_deg=5.0, t=(0.0, 0.0, 3.0))
    p = solve(KITE, (1, 2, 3, 4), image(R, t), CAM)
    assert p.status == "ok"
    assert len(p.alternatives) == 1 and p.other_reproj_px > p.reproj_px
    assert p.angles() == pytest.approx((5.0, 8.0, 30.0), abs=0.05)


def test_three_leds_need_continuity():
    R, t = pose(40.0, t=(0.2, 0.1, 18.0))
    uv = image(R, t, ids=(1, 2, 3))
    alone = solve(KITE, (1, 2, 3), uv, CAM)
    assert alone.method == "ap3p"
    assert alone.status in ("ambiguous", "ambiguous-tilt")
    if alone.status == "ambiguous-tilt":  # reported only where all fits agree on yaw and altitude
        assert abs(alone.angles()[2] - 40.0) < 1.0 and alone.t[2] == pytest.approx(18.0, rel=0.01)
    prev = solve(KITE, (1, 2, 3, 4), image(*pose(39.5, t=(0.2, 0.1, 18.0))), CAM)
    p = solve(KITE, (1, 2, 3), uv, CAM, prev=prev)
    assert p.good
    assert abs(p.angles()[2] - 40.0) < 1.0


def test_gaps_are_reported_not_poses():
    R, t = pose(10.0)
    uv = image(R, t)
    few = solve(KITE, (1, 2), uv[:2], CAM)
    assert few.status == "too-few" and not few.good and "needs 3" in few.reason
    swapped = solve(KITE, (2, 1, 3, 4), uv, CAM)  # two IDs exchanged: no pose fits
    assert swapped.status == "bad-fit" and not swapped.good
    assert "reprojection error" in swapped.reason or "in front of the camera" in swapped.reason
    assert "position_m" not in swapped.to_dict()
    dup = solve(KITE, (1, 1, 3, 4), uv, CAM)
    assert dup.status == "bad-fit"


def test_camera_files(tmp_path):
    import json

    f = tmp_path / "truth.json"
    f.write_text(json.dumps({"camera": {"K": [[100.0, 0, 50], [0, 100.0, 40], [0, 0, 1]],
                                        "distortion": [-0.1, 0.0, 0.0, 0.0, 0.0], "width": 100, "height": 80}}))
    cam = load_camera(f)
    assert cam.K[0, 0] == 100.0 and cam.dist[0] == -0.1 and cam.width == 100
    y = tmp_path / "cam.yaml"
    y.write_text("f_px: 200\ncx: 10\ncy: 20\nk1: 0.01\n")
    assert load_camera(y).K[1, 2] == 20.0
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"K": [[0, 0, 1], [0, 1, 1], [0, 0, 1]]}))
    with pytest.raises(PoseError, match="positive focal"):
        load_camera(bad)
    with pytest.raises(PoseError, match="no camera intrinsics"):
        camera_from_dict({"foo": 1})
