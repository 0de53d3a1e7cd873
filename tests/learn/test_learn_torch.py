"""The numpy inference equals the torch model (skipped where torch, the ``learn`` extra, is missing)."""


import numpy as np
import pytest

torch = pytest.importorskip("torch")

from npulse.host.learn.detector import PointNetDetector, default_weights_path  # noqa: E402
from npulse.host.learn.features import N_FEATURES, window_points  # noqa: E402
from npulse.host.learn.model import PointNetLED, matched_loss, point_labels  # noqa: E402

from _learnposehelpers import blob_window, run_cli  # noqa: E402

META = {"format": "npulse-pointnet", "version": 1, "n_points": 64, "slots": 4, "features": N_FEATURES,
        "point": [32, 48, 64], "head": [32, 16]}


def _close(torch_out, np_out):
    for a, b in zip(torch_out, np_out):
        np.testing.assert_allclose(a.detach().numpy(), b, rtol=1e-4, atol=1e-5)


def test_numpy_equals_torch_random_model():
    torch.manual_seed(0)
    m = PointNetLED(N_FEATURES, (32, 48, 64), (32, 16), 4, 16).eval()
    for p in m.parameters():  # not the near-zero initial output layer
        torch.nn.init.normal_(p, std=0.3)
    det = PointNetDetector.from_arrays(m.export(META))
    pts = np.random.default_rng(1).normal(size=(5, 64, N_FEATURES)).astype(np.float32)
    with torch.no_grad():
        _close(m(torch.from_numpy(pts)), det.forward(pts))


def test_numpy_equals_torch_committed_weights():
    path = default_weights_path()
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    m = PointNetLED.from_arrays(arrays).eval()
    det = PointNetDetector.load(path)
    rng = np.random.default_rng(2)
    x, y, _ = blob_window([(600, 300), (640, 300), (600, 340), (645, 338)], rng)
    ps, _ = window_points(x, y, 1280, 720, det.n_points)
    with torch.no_grad():
        _close(m(torch.from_numpy(ps.pts[None])), det.forward(ps.pts[None]))


def test_matched_loss_is_permutation_invariant():
    g = torch.Generator().manual_seed(0)
    xy = torch.randn(3, 4, 2, generator=g)
    logit = torch.randn(3, 4, generator=g)
    target = torch.randn(3, 4, 2, generator=g)
    vis = torch.tensor([[True, True, True, True], [True, False, True, False], [False] * 4])
    base = matched_loss(xy, logit, target, vis)[0]
    perm = torch.tensor([2, 0, 3, 1])
    assert torch.allclose(base, matched_loss(xy, logit, target[:, perm], vis[:, perm])[0])
    assert torch.allclose(base, matched_loss(xy[:, perm], logit[:, perm], target, vis)[0])
    # a perfect prediction of the visible LEDs costs only the visibility term
    exact = matched_loss(target.clone(), torch.where(vis, 20.0, -20.0), target, vis)
    assert float(exact[1]) == pytest.approx(0.0, abs=1e-9) and float(exact[2]) < 1e-6


def test_point_labels_use_pixels():
    pts = torch.zeros(1, 3, N_FEATURES)
    pts[0, :, 4] = float(np.log(10.0) / 5.0)  # scale 10 px per unit
    pts[0, 1, 0] = 0.15  # 1.5 px from the LED
    pts[0, 2, 0] = 0.35  # 3.5 px
    target = torch.zeros(1, 1, 2)
    lab = point_labels(pts, target, torch.tensor([[True]]))
    assert lab.tolist() == [[1.0, 1.0, 0.0]]
    assert point_labels(pts, target, torch.tensor([[False]])).sum() == 0


def test_train_detector_cli_tiny(tmp_path, capsys):
    out = tmp_path / "w.npz"
    rc = run_cli(["train-detector", "--scenarios", "outdoor-d10", "--sim-seeds", "1", "--duration", "0.3",
                  "--stride", "6", "--epochs", "1", "--n-points", "32", "-o", str(out)])
    assert rc == 0 and "wrote" in capsys.readouterr().out
    det = PointNetDetector.load(out)
    assert det.n_points == 32 and det.meta["epochs"] == 1 and det.meta["scenarios"] == ["outdoor-d10"]


def test_train_detector_rejects_bad_arguments(tmp_path, capsys):
    assert run_cli(["train-detector", "--scenarios", "nowhere", "-o", str(tmp_path / "w.npz")]) == 1
    assert "unknown scenario" in capsys.readouterr().err
    assert run_cli(["train-detector", "--epochs", "0", "-o", str(tmp_path / "w.npz")]) == 1
