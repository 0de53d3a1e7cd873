"""LED layout files: LED id -> position in the rig's body frame (metres).

Format (YAML)::

    layout: uav-kite              # a name (optional)
    description: ...              # optional
    units: m                      # optional; only metres
    frame: ...                    # optional free text
    leds:
      1: [0.3192, 0.0, 0.15]      # LED id (the mode-3 ID, 1..P) -> [x, y, z]
      2: [-0.0392, 0.15, 0.15]
      ...

Validation (errors name ``FILE:LINE``): a mapping with known keys; at least 3 LEDs; integer IDs
>= 1; three finite numbers each; no two LEDs closer than 1 mm; not all on one line (degenerate: no
pose). ``check_codebook`` then requires the IDs to be exactly 1..P of the codebook.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from npulse.protocol.errors import CodebookError
from npulse.protocol.yamlsrc import load_located

from .errors import LayoutError, PoseError

KEYS = ("layout", "description", "units", "frame", "leds")
MIN_SEPARATION_M = 1e-3


@dataclass(frozen=True)
class Layout:
    name: str
    ids: tuple[int, ...]
    points: np.ndarray  # (P, 3) body frame, m, in the order of ids
    path: str
    coplanar: bool

    def __len__(self) -> int:
        return len(self.ids)

    def points_of(self, ids) -> np.ndarray:
        index = {i: k for k, i in enumerate(self.ids)}
        return self.points[[index[i] for i in ids]]

    def to_dict(self) -> dict:
        return {"name": self.name, "path": self.path, "coplanar": self.coplanar,
                "leds": {str(i): p.tolist() for i, p in zip(self.ids, self.points)}}


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(float(v))


def parse_layout(text: str, path: str) -> Layout:
    try:
        doc = load_located(text, path)
    except CodebookError as exc:
        raise LayoutError(exc.path, exc.line, exc.message) from None
    if not isinstance(doc.value, dict):
        raise LayoutError(path, doc.line, "a layout is a mapping with a 'leds' entry")
    for k in doc.value:
        if k not in KEYS:
            raise LayoutError(path, doc.line_of(k), f"unknown key {k!r} (known: {', '.join(KEYS)})")
    name = doc.value.get("layout", os.path.splitext(os.path.basename(path))[0])
    if not isinstance(name, str):
        raise LayoutError(path, doc.line_of("layout"), "'layout' must be a name (text)")
    units = doc.value.get("units", "m")
    if units != "m":
        raise LayoutError(path, doc.line_of("units"), f"units must be 'm' (metres), got {units!r}")
    if "leds" not in doc.value:
        raise LayoutError(path, doc.line, "no 'leds' entry (LED id -> [x, y, z] in metres)")
    leds = doc.child("leds")
    if not isinstance(leds.value, dict):
        raise LayoutError(path, leds.line, "'leds' must map LED ids to [x, y, z]")
    ids, pts = [], []
    for key, val in leds.value.items():
        line = leds.line_of(key)
        if isinstance(key, bool) or not isinstance(key, int) or key < 1:
            raise LayoutError(path, line, f"LED id {key!r} is not an integer >= 1")
        if not isinstance(val, list) or len(val) != 3 or not all(_is_number(v) for v in val):
            raise LayoutError(path, line, f"LED {key}: position must be three finite numbers [x, y, z] (m), got {val!r}")
        p = np.array(val, dtype=np.float64)
        for i, q in zip(ids, pts):
            if np.linalg.norm(p - q) < MIN_SEPARATION_M:
                raise LayoutError(path, line, f"LED {key} is at the position of LED {i} (closer than 1 mm)")
        ids.append(int(key))
        pts.append(p)
    if len(ids) < 3:
        raise LayoutError(path, leds.line, f"a pose needs at least 3 LEDs, the layout has {len(ids)}")
    P = np.array(pts)
    s = np.linalg.svd(P - P.mean(axis=0), compute_uv=False)
    if s[1] < 1e-3 * s[0] or s[1] < 1e-4:
        raise LayoutError(path, leds.line, "degenerate layout: the LEDs lie on one line (no pose can be solved)")
    coplanar = bool(s[2] <= 1e-4 * s[0] + 1e-7)
    return Layout(name, tuple(ids), P, path, coplanar)


def load_layout(path) -> Layout:
    p = os.fspath(path)
    try:
        with open(p, encoding="utf-8") as f:
            text = f.read()
    except OSError as exc:
        raise LayoutError(p, None, f"cannot read the layout: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise LayoutError(p, None, "not a text (UTF-8) file") from None
    return parse_layout(text, p)


def check_codebook(layout: Layout, codebook) -> None:
    """The layout must give a position for each of the codebook's LED IDs 1..P, and no others."""
    P = int(codebook.link.leds)
    want = set(range(1, P + 1))
    have = set(layout.ids)
    if have != want:
        missing = sorted(want - have)
        extra = sorted(have - want)
        parts = [f"the layout has {len(have)} LEDs, codebook {codebook.name!r} has P = {P} (IDs 1..{P})"]
        if missing:
            parts.append(f"missing: {', '.join(map(str, missing))}")
        if extra:
            parts.append(f"not in the codebook: {', '.join(map(str, extra))}")
        raise PoseError(f"{layout.path}: " + "; ".join(parts))
