"""``PointNetDetector``: numpy inference of the learned LED detector from an ``.npz`` weights file.

The network (``model.py`` trains it with torch): a shared MLP over the points (``features.py``),
global max pooling, a light regression head giving ``2 * slots`` normalised centre coordinates plus
a learnable bias term (the paper's), and — beyond the paper — one visibility logit per slot. The
detector returns the slots whose visibility probability is at least ``threshold``, each refined by
a short mean-shift on the window's events (``features.refine``), as receiver ``Cluster`` objects.

Beyond the paper, a per-point head (PointNet's segmentation branch: the point's feature after
point layer ``seg_from`` concatenated with the global feature) scores each point as LED or
clutter; the detector moves each visible slot to the count-weighted mean of the LED points
nearest to it, which is what makes its centres sub-pixel (the regression alone is off by a few
pixels; ``detect(..., refine_centres=False)`` gives it as it is).

Weights file (``np.savez``; no pickles): ``point_W{i}``, ``point_b{i}``, ``head_W{i}``,
``head_b{i}`` and ``seg_W{i}``, ``seg_b{i}`` (W as (in, out)), ``out_bias`` (2 * slots,), ``meta``: a JSON string with
``format`` ("npulse-pointnet"), ``version``, ``n_points``, ``slots``, ``features``, ``threshold``
and training provenance.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from scipy.spatial import cKDTree

from npulse.host.receiver.detect import Cluster, register_detector

from .errors import WeightsError
from .features import N_FEATURES, PointSet, denormalise, refine, window_points

FORMAT = "npulse-pointnet"
VERSION = 1
WEIGHTS_ENV = "NPULSE_POINTNET_WEIGHTS"
_PKG_WEIGHTS = Path(__file__).resolve().parent / "pointnet-leds.npz"


def default_weights_path() -> Path:
    """$NPULSE_POINTNET_WEIGHTS, else the committed ``host/learn/pointnet-leds.npz`` (package data)."""
    env = os.environ.get(WEIGHTS_ENV)
    return Path(env) if env else _PKG_WEIGHTS


@dataclass
class PointNetDetector:
    point_layers: list[tuple[np.ndarray, np.ndarray]]
    head_layers: list[tuple[np.ndarray, np.ndarray]]
    out_bias: np.ndarray
    meta: dict = field(default_factory=dict)
    threshold: float = 0.5
    refine_iters: int = 2
    seg_layers: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    seg_from: int = 1
    point_threshold: float = 0.5
    link_px: float = 2.5  # LED points closer than this belong to one LED
    min_weight: int = 20  # a LED-point group needs this many events in the window

    @property
    def n_points(self) -> int:
        return int(self.meta["n_points"])

    @property
    def slots(self) -> int:
        return int(self.meta["slots"])

    # -- loading -------------------------------------------------------------------------------
    @classmethod
    def load(cls, path=None) -> "PointNetDetector":
        """Load a weights file (None: ``default_weights_path()``)."""
        p = Path(path) if path is not None else default_weights_path()
        try:
            with np.load(p, allow_pickle=False) as z:
                arrays = {k: z[k] for k in z.files}
        except FileNotFoundError:
            raise WeightsError(f"{p}: no such weights file (train one with `npulse train-detector`)") from None
        except (OSError, ValueError) as exc:
            raise WeightsError(f"{p}: not a readable .npz weights file: {exc}") from None
        return cls.from_arrays(arrays, str(p))

    @classmethod
    def from_arrays(cls, arrays: dict, where: str = "weights") -> "PointNetDetector":
        if "meta" not in arrays:
            raise WeightsError(f"{where}: no 'meta' entry: not an npulse PointNet weights file")
        try:
            meta = json.loads(str(arrays["meta"]))
        except ValueError:
            raise WeightsError(f"{where}: 'meta' is not JSON") from None
        if meta.get("format") != FORMAT:
            raise WeightsError(f"{where}: format {meta.get('format')!r}, expected {FORMAT!r}")
        if meta.get("version") != VERSION:
            raise WeightsError(f"{where}: weights version {meta.get('version')!r}, this npulse reads {VERSION}")

        def layers(prefix):
            out = []
            i = 0
            while f"{prefix}_W{i}" in arrays:
                W = np.asarray(arrays[f"{prefix}_W{i}"], dtype=np.float32)
                b = np.asarray(arrays.get(f"{prefix}_b{i}"), dtype=np.float32)
                if W.ndim != 2 or b.shape != (W.shape[1],):
                    raise WeightsError(f"{where}: {prefix} layer {i} has shapes {W.shape}, {b.shape}")
                out.append((W, b))
                i += 1
            return out

        pl, hl, sl = layers("point"), layers("head"), layers("seg")
        if not pl or not hl:
            raise WeightsError(f"{where}: missing point or head layers")
        slots = int(meta.get("slots", 0))
        if pl[0][0].shape[0] != int(meta.get("features", -1)) or meta.get("features") != N_FEATURES:
            raise WeightsError(f"{where}: input width {pl[0][0].shape[0]}, this npulse makes {N_FEATURES} features")
        dims = [W.shape for W, _ in pl + hl]
        for (a, b) in zip(dims, dims[1:]):
            if a[1] != b[0]:
                raise WeightsError(f"{where}: layer widths do not chain: {dims}")
        if hl[-1][0].shape[1] != 3 * slots:
            raise WeightsError(f"{where}: head output {hl[-1][0].shape[1]}, expected 3 x {slots} slots")
        ob = np.asarray(arrays.get("out_bias", np.zeros(2 * slots)), dtype=np.float32)
        if ob.shape != (2 * slots,):
            raise WeightsError(f"{where}: out_bias has shape {ob.shape}, expected ({2 * slots},)")
        seg_from = int(meta.get("seg_from", 1))
        if sl:
            if not 0 <= seg_from < len(pl) or sl[0][0].shape[0] != pl[seg_from][0].shape[1] + pl[-1][0].shape[1] \
                    or sl[-1][0].shape[1] != 1:
                raise WeightsError(f"{where}: the per-point head does not fit the point layers")
        return cls(pl, hl, ob, meta, float(meta.get("threshold", 0.5)), int(meta.get("refine_iters", 2)), sl,
                   seg_from, float(meta.get("point_threshold", 0.5)), float(meta.get("link_px", 2.5)),
                   int(meta.get("min_weight", 20)))

    def to_arrays(self) -> dict:
        d = {}
        for prefix, layers in (("point", self.point_layers), ("head", self.head_layers)):
            for i, (W, b) in enumerate(layers):
                d[f"{prefix}_W{i}"] = W.astype(np.float32)
                d[f"{prefix}_b{i}"] = b.astype(np.float32)
        for i, (W, b) in enumerate(self.seg_layers):
            d[f"seg_W{i}"] = W.astype(np.float32)
            d[f"seg_b{i}"] = b.astype(np.float32)
        d["out_bias"] = self.out_bias.astype(np.float32)
        d["meta"] = np.array(json.dumps(self.meta))
        return d

    def save(self, path) -> None:
        np.savez_compressed(path, **self.to_arrays())

    # -- inference -----------------------------------------------------------------------------
    def forward(self, pts: np.ndarray):
        """(centres (..., slots, 2) normalised, visibility logits (..., slots), per-point LED logits
        (..., n_points) or None) for point sets (..., n_points, features)."""
        h = np.asarray(pts, dtype=np.float32)
        local = None
        for i, (W, b) in enumerate(self.point_layers):
            h = np.maximum(h @ W + b, 0.0)
            if i == self.seg_from:
                local = h
        g0 = h.max(axis=-2)
        g = g0
        for W, b in self.head_layers[:-1]:
            g = np.maximum(g @ W + b, 0.0)
        W, b = self.head_layers[-1]
        out = g @ W + b
        S = self.slots
        xy = (out[..., :2 * S] + self.out_bias).reshape(out.shape[:-1] + (S, 2))
        seg = None
        if self.seg_layers:
            (W0, b0), (W1, b1) = self.seg_layers[0], self.seg_layers[-1]
            # [local, global] @ W0 == local @ W0[:k] + global @ W0[k:]
            k = local.shape[-1]
            z = np.maximum(local @ W0[:k] + (g0 @ W0[k:])[..., None, :] + b0, 0.0)
            for W, b in self.seg_layers[1:-1]:
                z = np.maximum(z @ W + b, 0.0)
            seg = (z @ W1 + b1)[..., 0]
        return xy, out[..., 2 * S:], seg

    def predict(self, ps: PointSet):
        """(centres in px (slots, 2), visibility probability (slots,), per-point LED probability
        (n_points,) or None) of one point set, before the per-point refinement."""
        xy, logit, seg = self.forward(ps.pts)
        pp = None if seg is None else _sigmoid(seg)
        return denormalise(ps, xy), _sigmoid(logit), pp

    def detect(self, x: np.ndarray, y: np.ndarray, t: np.ndarray | None, width: int, height: int,
               refine_centres: bool = True) -> list[Cluster]:
        """The visible LEDs in one detection window (events x, y; ``t`` is accepted for the
        receiver's interface and not used), as Clusters (centre, events, RMS radius).

        If no slot has visibility >= ``threshold`` the window has no LED. Otherwise the points the
        per-point head calls LED (probability >= ``point_threshold``) are grouped (pixels closer
        than ``link_px``); the groups with at least ``min_weight`` events, heaviest first, at most
        ``slots`` of them, are the detections (count-weighted centres). The regressed centres are
        a few pixels off (see ``compare``); matching slots to groups one-to-one by them lost LEDs
        when the visibility head under-counted, so they are not used for the output. ``refine_centres=False``: the regressed centres as they
        are (the paper's output), weight = the slot's visibility in per mille."""
        ps, counts = window_points(x, y, width, height, self.n_points)
        if ps is None:
            return []
        xy, prob, pp = self.predict(ps)
        keep = np.flatnonzero(prob >= self.threshold)
        if keep.size == 0:
            return []
        keep = keep[np.argsort(-prob[keep])]
        centres = xy[keep]
        if not refine_centres:
            return [Cluster(float(cx), float(cy), int(1000 * prob[k]), 1.0) for (cx, cy), k in zip(centres, keep)
                    if 0 <= cx < width and 0 <= cy < height]
        if pp is None:  # weights without a per-point head: mean-shift on the window's events
            ref = refine(counts, width, height, centres, self.refine_iters)
            return _dedupe([Cluster(float(a), float(b), int(w), float(r)) for a, b, w, r in ref if w > 0],
                           width, height)
        n = min(ps.n_pixels, self.n_points)
        led = np.flatnonzero(pp[:n] >= self.point_threshold)
        if led.size == 0:
            return []
        pxy = denormalise(ps, ps.pts[led, :2].astype(np.float64))
        pxy = np.round(pxy)  # back to the pixel grid (the features are exact up to float32)
        w = counts[(pxy[:, 1].astype(np.int64) * width + pxy[:, 0].astype(np.int64)).clip(0, counts.size - 1)]
        blobs = [b for b in _blobs(pxy, w.astype(np.float64), self.link_px) if b.weight >= self.min_weight]
        blobs.sort(key=lambda b: -b.weight)
        out = blobs[: self.slots]
        return _dedupe(out, width, height)


def _blobs(pxy: np.ndarray, w: np.ndarray, link_px: float) -> list[Cluster]:
    """Single-linkage groups of LED points (pixels closer than ``link_px``): count-weighted centre,
    events, RMS radius."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n = len(pxy)
    pairs = cKDTree(pxy).query_pairs(link_px, output_type="ndarray")
    g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n)) if len(pairs) else \
        coo_matrix((n, n))
    k, lab = connected_components(g, directed=False)
    out = []
    for j in range(k):
        m = lab == j
        sw = w[m].sum()
        if sw <= 0:
            continue
        cx, cy = (pxy[m] * w[m, None]).sum(axis=0) / sw
        r2 = (w[m] * ((pxy[m, 0] - cx) ** 2 + (pxy[m, 1] - cy) ** 2)).sum() / sw
        out.append(Cluster(float(cx), float(cy), int(sw), float(np.sqrt(max(r2, 0.0)))))
    return out


def _sigmoid(z) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-np.asarray(z, dtype=np.float64)))


def _dedupe(clusters: list[Cluster], width: int, height: int, min_px: float = 1.5) -> list[Cluster]:
    """Drop clusters outside the sensor and the lighter of two closer than ``min_px``."""
    out: list[Cluster] = []
    for c in sorted(clusters, key=lambda c: -c.weight):
        if not (0 <= c.x < width and 0 <= c.y < height):
            continue
        if any(np.hypot(c.x - o.x, c.y - o.y) < min_px for o in out):
            continue
        out.append(c)
    return out


class _WindowDetector:
    """The receiver's view of the model: clusters from the detection window's events."""

    def __init__(self, model: PointNetDetector, width: int, height: int):
        self.model, self.width, self.height = model, width, height

    def detect(self, hist, cells, window_events):
        w = window_events
        return self.model.detect(w["x"], w["y"], w["t"], self.width, self.height)


register_detector("pointnet", lambda cfg, w, h: _WindowDetector(PointNetDetector.load(cfg.detector_weights), w, h),
                  needs_events=True)
