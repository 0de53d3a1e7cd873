"""Training of the learned detector on simulated windows (torch on the CPU).

``build_dataset`` cuts windows from the scenarios (``data.iter_windows``) and turns each into the
network's point set (``features``) and normalised targets; ``train`` fits ``model.PointNetLED``
with Adam, random rotations and flips of each window (the detector should not care about the
rig's heading), and returns the numpy weights (``detector.PointNetDetector``).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass

import numpy as np

from .errors import LearnError
from .features import N_FEATURES, normalise, window_points

DEFAULT_SCENARIOS = "uav,lab"


@dataclass
class Dataset:
    pts: np.ndarray  # (M, N, F) float32
    target: np.ndarray  # (M, P, 2) float32, normalised
    visible: np.ndarray  # (M, P) bool
    scenario: np.ndarray  # (M,) str

    def __len__(self) -> int:
        return self.pts.shape[0]

    def save(self, path) -> None:
        np.savez_compressed(path, pts=self.pts, target=self.target, visible=self.visible, scenario=self.scenario)

    @classmethod
    def load(cls, path) -> "Dataset":
        with np.load(path, allow_pickle=False) as z:
            return cls(z["pts"], z["target"], z["visible"], z["scenario"])


def build_dataset(scenarios, seeds, duration_s: float, stride: int, n_points: int, progress=None) -> Dataset:
    from .data import iter_windows

    pts, tgt, vis, names = [], [], [], []
    for scn in scenarios:
        n0 = len(pts)
        for seed in seeds:
            for win in iter_windows(scn, seed, duration_s, stride):
                ps, _ = window_points(win.x, win.y, win.width, win.height, n_points)
                if ps is None:
                    continue
                pts.append(ps.pts)
                tgt.append(normalise(ps, win.centre).astype(np.float32))
                vis.append(win.visible.copy())
                names.append(scn)
        if progress:
            progress(f"{scn}: {len(pts) - n0} windows, {int(np.sum(vis[n0:])) if len(pts) > n0 else 0} visible LEDs")
    if not pts:
        raise LearnError("no training windows (all windows empty)")
    return Dataset(np.stack(pts), np.stack(tgt), np.stack(vis), np.array(names))


def _augment(torch, pts, target, gen):
    """Random rotation and flip of the (x, y) features and targets, per window."""
    B = pts.shape[0]
    th = torch.rand(B, generator=gen) * (2 * np.pi)
    c, s = torch.cos(th), torch.sin(th)
    flip = torch.where(torch.rand(B, generator=gen) < 0.5, -1.0, 1.0)
    R = torch.stack([torch.stack([c * flip, -s], -1), torch.stack([s * flip, c], -1)], -2)  # (B, 2, 2)
    pts = pts.clone()
    pts[..., :2] = torch.einsum("bij,bnj->bni", R, pts[..., :2])
    target = torch.einsum("bij,bnj->bni", R, target)
    return pts, target


def train(ds: Dataset, epochs: int = 20, seed: int = 0, batch: int = 64, lr: float = 2e-3,
          point=(64, 128, 256), head=(128, 64), threads: int | None = None, progress=None,
          extra_meta: dict | None = None, seg_weight: float = 0.5) -> dict:
    """Fit the model; returns the weight arrays for ``PointNetDetector.from_arrays``."""
    from .model import PointNetLED, matched_loss, point_labels, require_torch, seg_loss

    torch = require_torch()
    if threads:
        torch.set_num_threads(threads)
    torch.manual_seed(seed)
    gen = torch.Generator().manual_seed(seed)
    slots = ds.target.shape[1]
    model = PointNetLED(N_FEATURES, point, head, slots)
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    M = len(ds)
    steps = epochs * -(-M // batch)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=lr, total_steps=max(steps, 1), pct_start=0.15)
    P = torch.from_numpy(ds.pts)
    T = torch.from_numpy(ds.target)
    V = torch.from_numpy(ds.visible)
    t0 = time.time()
    for ep in range(epochs):
        perm = torch.randperm(M, generator=gen)
        tot = coord_sum = bce_sum = seg_sum = 0.0
        nb = 0
        for i in range(0, M, batch):
            idx = perm[i:i + batch]
            pts, tgt = _augment(torch, P[idx], T[idx], gen)
            xy, logit, seg = model(pts)
            loss, coord, bce = matched_loss(xy, logit, tgt, V[idx])
            sl = seg_loss(seg, point_labels(pts, tgt, V[idx]))
            loss = loss + seg_weight * sl
            seg_sum += float(sl.detach())
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            tot += float(loss.detach())
            coord_sum += float(coord)
            bce_sum += float(bce)
            nb += 1
        if progress:
            progress(f"epoch {ep + 1}/{epochs}: loss {tot / nb:.4f} (centre MSE {coord_sum / nb:.4f}, "
                     f"visibility BCE {bce_sum / nb:.4f}, point BCE {seg_sum / nb:.4f}), {time.time() - t0:.0f} s")
    meta = {"format": "npulse-pointnet", "version": 1, "n_points": int(ds.pts.shape[1]), "slots": slots,
            "features": N_FEATURES, "threshold": 0.3, "point_threshold": 0.3, "link_px": 2.5,
            "min_weight": 20, "refine_iters": 2, "point": list(point),
            "head": list(head), "epochs": epochs, "seed": seed, "windows": M,
            "train_seconds": round(time.time() - t0, 1)}
    meta.update(extra_meta or {})
    model.eval()
    return model.export(meta)


def write_weights(arrays: dict, path) -> None:
    try:
        np.savez_compressed(path, **arrays)
    except OSError as exc:
        raise LearnError(f"{path}: cannot write the weights: {exc.strerror or exc}") from None


def describe(arrays: dict) -> str:
    return json.loads(str(arrays["meta"]))
