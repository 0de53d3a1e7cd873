"""The torch model of the learned detector (training only; inference is numpy, ``detector.py``).

PointNet-style (the paper, Sect. II-B): a shared MLP applied to every point, global max pooling,
a light regression head with ``2 * slots`` outputs (the LED centres, normalised) plus a learnable
bias term, and — beyond the paper — ``slots`` visibility logits. Loss: the slots are matched to the
visible true LEDs by the Hungarian algorithm (permutation invariant), then the mean squared error
of the matched centres plus a binary cross-entropy on the visibility of every slot (a slot matched
to a visible LED should say visible, the others not).
"""

from __future__ import annotations

import numpy as np

from .errors import LearnError
from .features import N_FEATURES

try:  # torch is the optional extra ``learn``; only training needs it
    import torch
    from torch import nn
except ImportError:  # pragma: no cover - exercised where torch is missing
    torch = None
    nn = None


def require_torch():
    if torch is None:
        raise LearnError("training needs torch: pip install 'npulse[learn]' (torch==2.13.0, the CPU build)")
    return torch


if nn is not None:

    class PointNetLED(nn.Module):
        def __init__(self, features: int = N_FEATURES, point=(64, 128, 256), head=(128, 64), slots: int = 4,
                     seg_hidden: int = 64):
            super().__init__()
            self.slots = slots
            dims = [features, *point]
            self.point = nn.ModuleList(nn.Linear(a, b) for a, b in zip(dims, dims[1:]))
            hd = [point[-1], *head]
            self.head = nn.ModuleList(nn.Linear(a, b) for a, b in zip(hd, hd[1:]))
            self.out = nn.Linear(hd[-1], 3 * slots)
            self.out_bias = nn.Parameter(torch.zeros(2 * slots))  # the paper's learnable bias term
            nn.init.normal_(self.out.weight, std=1e-3)
            nn.init.zeros_(self.out.bias)
            # beyond the paper: a per-point LED score from the point's own feature (after point
            # layer ``seg_from``) and the global feature, as in PointNet's segmentation network
            self.seg_from = min(1, len(point) - 1)
            sd = [point[self.seg_from] + point[-1], seg_hidden]
            self.seg = nn.ModuleList([nn.Linear(sd[0], sd[1]), nn.Linear(sd[1], 1)])

        def forward(self, pts):
            h = pts
            local = None
            for i, layer in enumerate(self.point):
                h = torch.relu(layer(h))
                if i == self.seg_from:
                    local = h
            g0 = h.max(dim=-2).values
            g = g0
            for layer in self.head:
                g = torch.relu(layer(g))
            o = self.out(g)
            S = self.slots
            xy = (o[..., :2 * S] + self.out_bias).reshape(*o.shape[:-1], S, 2)
            z = torch.cat([local, g0.unsqueeze(-2).expand(*local.shape[:-1], g0.shape[-1])], dim=-1)
            z = self.seg[1](torch.relu(self.seg[0](z))).squeeze(-1)
            return xy, o[..., 2 * S:], z

        @classmethod
        def from_arrays(cls, arrays: dict) -> "PointNetLED":
            """The torch model of a weights file (``export``'s inverse), for checks and fine-tuning."""
            import json

            meta = json.loads(str(arrays["meta"]))
            point = [arrays[f"point_W{i}"].shape[1] for i in range(len(meta["point"]))]
            head = [arrays[f"head_W{i}"].shape[1] for i in range(len(meta["head"]))]
            m = cls(int(meta["features"]), tuple(point), tuple(head), int(meta["slots"]),
                    int(arrays["seg_W0"].shape[1]))
            with torch.no_grad():
                for i, l in enumerate(m.point):
                    l.weight.copy_(torch.from_numpy(arrays[f"point_W{i}"].T.copy()))
                    l.bias.copy_(torch.from_numpy(arrays[f"point_b{i}"]))
                for i, l in enumerate(list(m.head) + [m.out]):
                    l.weight.copy_(torch.from_numpy(arrays[f"head_W{i}"].T.copy()))
                    l.bias.copy_(torch.from_numpy(arrays[f"head_b{i}"]))
                for i, l in enumerate(m.seg):
                    l.weight.copy_(torch.from_numpy(arrays[f"seg_W{i}"].T.copy()))
                    l.bias.copy_(torch.from_numpy(arrays[f"seg_b{i}"]))
                m.out_bias.copy_(torch.from_numpy(arrays["out_bias"]))
            return m

        def export(self, meta: dict) -> dict:
            """The numpy weights (``detector.PointNetDetector.from_arrays`` reads them)."""
            import json

            d = {}
            for i, l in enumerate(self.point):
                d[f"point_W{i}"] = l.weight.detach().numpy().T.astype(np.float32)
                d[f"point_b{i}"] = l.bias.detach().numpy().astype(np.float32)
            layers = list(self.head) + [self.out]
            for i, l in enumerate(layers):
                d[f"head_W{i}"] = l.weight.detach().numpy().T.astype(np.float32)
                d[f"head_b{i}"] = l.bias.detach().numpy().astype(np.float32)
            d["out_bias"] = self.out_bias.detach().numpy().astype(np.float32)
            for i, l in enumerate(self.seg):
                d[f"seg_W{i}"] = l.weight.detach().numpy().T.astype(np.float32)
                d[f"seg_b{i}"] = l.bias.detach().numpy().astype(np.float32)
            meta = dict(meta, seg_from=self.seg_from)
            d["meta"] = np.array(json.dumps(meta))
            return d


def point_labels(pts, target, visible, radius_px: float = 2.0):
    """1 for a point within ``radius_px`` of a visible LED's true centre (pts carry log(s) / 5)."""
    s = torch.exp(5.0 * pts[:, :1, 4])  # (B, 1) px per normalised unit
    d = torch.linalg.norm(pts[:, :, None, :2] - target[:, None, :, :], dim=-1)  # (B, N, P)
    d = torch.where(visible[:, None, :], d, torch.full_like(d, 1e9))
    return (d.min(dim=-1).values * s <= radius_px).float()


def seg_loss(seg_logit, labels):
    pos = labels.sum()
    w = torch.clamp((labels.numel() - pos) / torch.clamp(pos, min=1.0), max=20.0)
    return torch.nn.functional.binary_cross_entropy_with_logits(seg_logit, labels, pos_weight=w)


def matched_loss(xy, logit, target, visible, vis_weight: float = 0.5):
    """Hungarian-matched MSE of the centres + BCE of the visibility (batch means).

    xy (B, S, 2), logit (B, S), target (B, P, 2), visible (B, P) bool."""
    from scipy.optimize import linear_sum_assignment

    B, S, _ = xy.shape
    d2 = ((xy[:, :, None, :] - target[:, None, :, :]) ** 2).sum(-1)  # (B, S, P)
    d2n = d2.detach().numpy()
    vis = visible.numpy().astype(bool)
    vis_t = torch.zeros_like(logit)
    coord_terms = []
    for b in range(B):
        cols = np.flatnonzero(vis[b])
        if cols.size == 0:
            continue
        r, c = linear_sum_assignment(d2n[b][:, cols])
        coord_terms.append(d2[b, r, cols[c]])
        vis_t[b, r] = 1.0
    coord = torch.cat(coord_terms).mean() / 2.0 if coord_terms else xy.sum() * 0.0
    bce = torch.nn.functional.binary_cross_entropy_with_logits(logit, vis_t)
    return coord + vis_weight * bce, coord.detach(), bce.detach()
