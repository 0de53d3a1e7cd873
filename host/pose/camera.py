"""Camera intrinsics for PnP: the pinhole matrix K and OpenCV distortion coefficients.

``load_camera(FILE)`` reads JSON or YAML holding either

- the simulator's ground truth (``npulse simulate`` writes ``NAME.json`` next to ``NAME.raw``): its
  ``camera`` entry is used;
- or a camera object: ``{"K": [[fx,0,cx],[0,fy,cy],[0,0,1]], "distortion": [k1,k2,p1,p2,k3],
  "width": W, "height": H}``, or ``{"f_px": f, "cx": .., "cy": .., "k1": .., "k2": ..}``.

Distortion follows OpenCV's model (the simulator's radial k1, k2 on normalised coordinates is
OpenCV's with p1 = p2 = k3 = 0).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from .errors import PoseError


@dataclass(frozen=True)
class CameraModel:
    K: np.ndarray  # (3, 3)
    dist: np.ndarray  # (n,) OpenCV distortion coefficients
    width: int | None = None
    height: int | None = None
    source: str = ""

    def to_dict(self) -> dict:
        return {"K": self.K.tolist(), "distortion": self.dist.tolist(), "width": self.width,
                "height": self.height, "source": self.source}

    def project(self, R: np.ndarray, t: np.ndarray, pts: np.ndarray) -> np.ndarray:
        from npulse.host.extras import require

        cv2 = require("cv2", "npulse pose")
        rvec, _ = cv2.Rodrigues(np.asarray(R, dtype=np.float64))
        uv, _ = cv2.projectPoints(np.asarray(pts, dtype=np.float64).reshape(-1, 1, 3), rvec,
                                  np.asarray(t, dtype=np.float64).reshape(3, 1), self.K, self.dist)
        return uv.reshape(-1, 2)


def _num(v, what: str, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise PoseError(f"{where}: {what} must be a finite number, got {v!r}")
    return float(v)


def camera_from_dict(d: dict, where: str = "camera") -> CameraModel:
    if not isinstance(d, dict):
        raise PoseError(f"{where}: a camera must be an object (K + distortion, or f_px/cx/cy)")
    if "camera" in d and isinstance(d["camera"], dict):  # the simulator's truth JSON
        return camera_from_dict(d["camera"], where)
    if "K" in d:
        K = d["K"]
        if not (isinstance(K, list) and len(K) == 3 and all(isinstance(r, list) and len(r) == 3 for r in K)):
            raise PoseError(f"{where}: K must be a 3 x 3 list of numbers")
        K = np.array([[_num(v, "K entry", where) for v in row] for row in K])
        dist = d.get("distortion", [])
    elif "f_px" in d:
        f = _num(d["f_px"], "f_px", where)
        cx = _num(d.get("cx", (d.get("width", 0) - 1) / 2), "cx", where)
        cy = _num(d.get("cy", (d.get("height", 0) - 1) / 2), "cy", where)
        K = np.array([[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]])
        dist = d.get("distortion", [d.get("k1", 0.0), d.get("k2", 0.0), 0.0, 0.0, 0.0])
    else:
        raise PoseError(f"{where}: no camera intrinsics (need 'K' or 'f_px', or a simulator truth JSON)")
    if K[0, 0] <= 0 or K[1, 1] <= 0 or K[2, 2] != 1.0:
        raise PoseError(f"{where}: K must have positive focal lengths and K[2][2] = 1")
    if not isinstance(dist, list) or len(dist) not in (0, 4, 5, 8, 12, 14):
        raise PoseError(f"{where}: distortion must be a list of 4, 5, 8, 12 or 14 OpenCV coefficients")
    dist = np.array([_num(v, "distortion coefficient", where) for v in dist] or [0.0] * 5)
    w, h = d.get("width"), d.get("height")
    return CameraModel(K, dist, int(w) if isinstance(w, int) else None, int(h) if isinstance(h, int) else None,
                       where)


def load_camera(path) -> CameraModel:
    p = os.fspath(path)
    try:
        with open(p, encoding="utf-8") as f:
            text = f.read()
    except OSError as exc:
        raise PoseError(f"{p}: cannot read the camera file: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise PoseError(f"{p}: not a text (JSON or YAML) file") from None
    try:
        d = json.loads(text)
    except ValueError:
        try:
            d = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise PoseError(f"{p}: neither JSON nor YAML: {exc}") from None
    return camera_from_dict(d, p)


def truth_next_to(event_file) -> Path | None:
    """The simulator's truth JSON next to an event file (same stem, ``.json``), if there is one."""
    p = Path(event_file)
    cand = p.with_suffix(".json") if p.suffix else p.with_name(p.name + ".json")
    if cand.is_file() and cand != p:
        return cand
    return None
