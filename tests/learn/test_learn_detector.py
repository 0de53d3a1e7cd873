import json
import os

import numpy as np
import pytest

from npulse.host.learn.data import iter_windows, parse_scenarios
from npulse.host.learn.detector import PointNetDetector, default_weights_path
from npulse.host.learn.errors import LearnError, WeightsError
from npulse.host.learn.compare import match, markdown_table, compare
from npulse.host.receiver.detect import Cluster


@pytest.fixture(scope="module")
def det():
    return PointNetDetector.load(None)


def test_committed_weights(det):
    p = default_weights_path()
    assert p.name == "pointnet-leds.npz" and os.path.getsize(p) < 2_000_000
    assert det.slots == 4 and det.n_points >= 64 and det.seg_layers
    assert det.meta["format"] == "npulse-pointnet" and det.meta["epochs"] >= 1


def test_empty_and_clutter_only_windows(det):
    assert det.detect(np.zeros(0, np.uint16), np.zeros(0, np.uint16), np.zeros(0, np.int64), 1280, 720) == []
    rng = np.random.default_rng(5)
    x = rng.integers(0, 1280, 400).astype(np.uint16)  # sparse noise: one event per pixel
    y = rng.integers(0, 720, 400).astype(np.uint16)
    assert len(det.detect(x, y, None, 1280, 720)) <= 1


@pytest.fixture(scope="module")
def lab_windows():
    return [w for w in iter_windows("outdoor-d10", seed=11, duration_s=0.32, stride=3) if w.t_end_us > 180_000]


def test_windows_carry_truth(lab_windows):
    assert lab_windows
    w = lab_windows[-1]
    assert w.centre.shape == (4, 2) and w.visible.dtype == bool and w.width == 1280
    assert all(win.x.size == win.y.size == win.t.size for win in lab_windows)
    assert any(win.visible.all() for win in lab_windows)


def test_pointnet_finds_the_lab_leds(det, lab_windows):
    errs, vis, hit = [], 0, 0
    for w in lab_windows:
        cl = det.detect(w.x, w.y, w.t, w.width, w.height)
        assert all(isinstance(c, Cluster) and c.weight > 0 for c in cl)
        n_vis, n_m, e, _ = match(cl, w.centre, w.visible)
        vis += n_vis
        hit += n_m
        errs += e
    assert vis > 0 and hit / vis >= 0.9
    assert np.median(errs) < 0.5


def test_match_and_table(lab_windows):
    centre = np.array([[10.0, 10.0], [50.0, 10.0], [0.0, 0.0], [0.0, 0.0]])
    vis = np.array([True, True, False, False])
    cl = [Cluster(10.5, 10.0, 5, 1.0), Cluster(80.0, 10.0, 5, 1.0)]
    assert match(cl, centre, vis) == (2, 1, [0.5], 1)
    assert match([], centre, vis) == (2, 0, [], 0)
    res = compare(["outdoor-d10"], seeds=(11,), duration_s=0.25, stride=8, detectors=("grid", "pointnet"))
    table = markdown_table(res)
    assert "| outdoor-d10 | grid |" in table and "| outdoor-d10 | pointnet |" in table and "**all lab**" in table


def test_bad_weights(tmp_path):
    with pytest.raises(WeightsError, match="no such weights file"):
        PointNetDetector.load(tmp_path / "none.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    with pytest.raises(WeightsError, match="not a readable"):
        PointNetDetector.load(junk)
    other = tmp_path / "other.npz"
    np.savez(other, meta=np.array(json.dumps({"format": "something"})))
    with pytest.raises(WeightsError, match="format"):
        PointNetDetector.load(other)
    with np.load(default_weights_path()) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["head_W0"] = arrays["head_W0"][:-1]
    with pytest.raises(WeightsError, match="chain"):
        PointNetDetector.from_arrays(arrays)


def test_scenario_groups():
    assert parse_scenarios("uav")[:3] == ["uav-mode1", "uav-mode2", "uav-mode3"]
    assert "indoor-dark" in parse_scenarios("lab")
    with pytest.raises(LearnError):
        parse_scenarios("moon")
    with pytest.raises(LearnError):
        parse_scenarios(",")


def test_inference_does_not_import_torch():
    import subprocess
    import sys

    code = ("import sys; from npulse.host.learn.detector import PointNetDetector; import numpy as np; "
            "d = PointNetDetector.load(None); d.detect(np.array([5, 5], np.uint16), np.array([6, 6], np.uint16), "
            "None, 64, 64); print('torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


def test_receiver_runs_with_the_pointnet_detector():
    from npulse.host.receiver import Receiver, ReceiverConfig
    from npulse.host.sim import simulate
    from npulse.protocol.generated import Paper90Codec

    r = simulate("outdoor-d10", seed=3, duration_s=0.5)
    rx = Receiver(Paper90Codec.codebook(), ReceiverConfig(detector="pointnet"))
    rx.feed(r.events)
    rx.flush()
    assert rx.tracker.tracks and rx.stats["steps"] > 50
