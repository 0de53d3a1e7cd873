"""PnP for one time: LED IDs + image positions + layout + camera -> the rig's pose, with a status.

Pose (R, t): camera-frame point = R @ body point + t (the simulator's convention), so ``t`` is the
body origin in the camera frame. For an upward-looking camera (the paper's tripod) the altitude is
``t[2]``; yaw, pitch, roll are read from ``R_LEVEL.T @ R = Rz(yaw) Ry(pitch) Rx(roll)`` with
``R_LEVEL = diag(1, -1, -1)`` (body x forward, y right, z down over a camera looking up).

Solvers (OpenCV ``solvePnPGeneric``):
- 4 or more coplanar LEDs: IPPE, which returns the two poses a plane seen in perspective allows.
  Both are kept: the one with the lower reprojection error wins when the other is clearly worse;
  when both fit equally well, the one closer to the previous pose (continuity) is taken;
- 4 or more non-coplanar LEDs: SQPnP (one solution);
- exactly 3 LEDs: AP3P (``solveP3P``; up to 4 solutions, all fitting exactly): only continuity
  with a recent previous pose can choose, else the time is ``ambiguous``.

Status: ``ok``; ``ambiguous-tilt`` (two solutions fit equally and agree on position and yaw — the
reported yaw and altitude are sound, roll and pitch may be the mirror image); ``ambiguous``
(solutions fit equally and disagree, and continuity cannot decide: a gap, no pose reported);
``bad-fit`` (reprojection error over ``max_reproj_px``: wrong IDs or positions; a gap);
``too-few`` (fewer than 3 identified LEDs; a gap). Only ``ok`` and ``ambiguous-tilt`` carry a pose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .camera import CameraModel
from .layout import Layout

R_LEVEL = np.diag([1.0, -1.0, -1.0])
GOOD = ("ok", "ambiguous-tilt")


@dataclass
class Pose:
    t_us: int
    status: str
    ids: tuple[int, ...]
    R: np.ndarray | None = None
    t: np.ndarray | None = None
    reproj_px: float | None = None  # RMS reprojection error of the chosen solution
    other_reproj_px: float | None = None  # ... of the best other solution
    method: str = ""
    reason: str = ""
    alternatives: list = field(default_factory=list)  # (R, t, err) of the other solutions

    @property
    def good(self) -> bool:
        return self.status in GOOD

    def angles(self) -> tuple[float, float, float] | None:
        """(roll, pitch, yaw) in degrees."""
        return None if self.R is None else angles_deg(self.R)

    def to_dict(self) -> dict:
        d = {"t_us": int(self.t_us), "status": self.status, "leds": list(self.ids), "method": self.method}
        if self.reason:
            d["reason"] = self.reason
        if self.good:
            r, p, y = self.angles()
            d.update(position_m=[round(float(v), 4) for v in self.t], altitude_m=round(float(self.t[2]), 4),
                     yaw_deg=round(y, 3), pitch_deg=round(p, 3), roll_deg=round(r, 3))
        if self.reproj_px is not None:
            d["reproj_px"] = round(float(self.reproj_px), 3)
        if self.other_reproj_px is not None:
            d["other_reproj_px"] = round(float(self.other_reproj_px), 3)
        return d


def angles_deg(R: np.ndarray) -> tuple[float, float, float]:
    M = R_LEVEL.T @ np.asarray(R)
    yaw = math.atan2(M[1, 0], M[0, 0])
    pitch = -math.asin(max(-1.0, min(1.0, M[2, 0])))
    roll = math.atan2(M[2, 1], M[2, 2])
    return math.degrees(roll), math.degrees(pitch), math.degrees(yaw)


def rotation_angle_deg(R1: np.ndarray, R2: np.ndarray) -> float:
    c = (np.trace(R1.T @ R2) - 1.0) / 2.0
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def _yaw_diff(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


def _rms(cam: CameraModel, R, t, obj, img) -> float:
    uv = cam.project(R, t, obj)
    return float(np.sqrt(np.mean(np.sum((uv - img) ** 2, axis=1))))


def _distance(a: tuple, prev: "Pose") -> float:
    """Continuity cost: rotation angle (deg) + relative translation change (in % of range)."""
    R, t = a[0], a[1]
    return rotation_angle_deg(R, prev.R) + 100.0 * float(np.linalg.norm(t - prev.t) / max(np.linalg.norm(prev.t), 1e-9))


def solve(layout: Layout, ids, img_pts, cam: CameraModel, t_us: int = 0, prev: Pose | None = None,
          max_reproj_px: float = 2.0, clear_ratio: float = 2.0, tilt_tol_deg: float = 1.0,
          tilt_tol_rel: float = 0.01) -> Pose:
    """One pose from identified LEDs (ids, (n, 2) px). ``prev``: the last good pose, for continuity
    (use only a recent one)."""
    from npulse.host.extras import require

    cv2 = require("cv2", "npulse pose")
    ids = tuple(int(i) for i in ids)
    if len(ids) < 3:
        return Pose(t_us, "too-few", ids, reason=f"{len(ids)} identified LED(s), a pose needs 3")
    if len(set(ids)) != len(ids):
        return Pose(t_us, "bad-fit", ids, reason="an LED ID appears twice")
    obj = layout.points_of(ids).astype(np.float64)
    img = np.asarray(img_pts, dtype=np.float64).reshape(-1, 2)
    if len(ids) == 3:
        flag, method = cv2.SOLVEPNP_AP3P, "ap3p"
    elif layout.coplanar:
        flag, method = cv2.SOLVEPNP_IPPE, "ippe"
    else:
        flag, method = cv2.SOLVEPNP_SQPNP, "sqpnp"
    try:
        if len(ids) == 3:  # OpenCV 5's solvePnPGeneric takes no 3-point P3P; solveP3P does
            n, rvecs, tvecs = cv2.solveP3P(obj.reshape(-1, 1, 3), img.reshape(-1, 1, 2), cam.K, cam.dist, flag)
        else:
            n, rvecs, tvecs, _ = cv2.solvePnPGeneric(obj.reshape(-1, 1, 3), img.reshape(-1, 1, 2), cam.K,
                                                     cam.dist, flags=flag)
    except cv2.error as exc:
        return Pose(t_us, "bad-fit", ids, method=method, reason=f"OpenCV: {str(exc).strip().splitlines()[-1]}")
    sols = []
    for rv, tv in zip(rvecs[:n], tvecs[:n]):
        R, _ = cv2.Rodrigues(rv)
        t = np.asarray(tv, dtype=np.float64).reshape(3)
        if np.any((R @ obj.T).T[:, 2] + t[2] <= 0) or not np.all(np.isfinite(t)):
            continue  # LEDs behind the camera
        sols.append((R, t, _rms(cam, R, t, obj, img)))
    if not sols:
        return Pose(t_us, "bad-fit", ids, method=method, reason="no solution in front of the camera")
    sols.sort(key=lambda s: s[2])
    best = sols[0]
    if best[2] > max_reproj_px:
        return Pose(t_us, "bad-fit", ids, best[0], best[1], best[2], sols[1][2] if len(sols) > 1 else None, method,
                    f"reprojection error {best[2]:.2f} px > {max_reproj_px:g} px")
    # the solutions that fit about as well as the best
    tie = [s for s in sols if s[2] <= clear_ratio * best[2] + 0.25 and s[2] <= max_reproj_px]
    other_err = sols[1][2] if len(sols) > 1 else None
    if len(tie) == 1:
        return Pose(t_us, "ok", ids, best[0], best[1], best[2], other_err, method, alternatives=sols[1:])
    if prev is not None and prev.good:
        ranked = sorted(tie, key=lambda s: _distance(s, prev))
        d0, d1 = _distance(ranked[0], prev), _distance(ranked[1], prev)
        if d1 > 3.0 * d0 + 1.0:
            chosen = ranked[0]
            rest = [s for s in sols if s is not chosen]
            return Pose(t_us, "ok", ids, chosen[0], chosen[1], chosen[2], rest[0][2] if rest else None,
                        method + "+continuity", alternatives=rest)
    else:
        ranked = tie
    chosen = ranked[0]
    rest = [s for s in sols if s is not chosen]
    # equal fits: sound yaw and altitude if all tied solutions agree on them
    yaws = [angles_deg(s[0])[2] for s in tie]
    alts = [s[1][2] for s in tie]
    pos = [s[1] for s in tie]
    agree = (max(_yaw_diff(y, yaws[0]) for y in yaws) <= tilt_tol_deg
             and max(abs(a - alts[0]) for a in alts) <= tilt_tol_rel * abs(alts[0])
             and max(np.linalg.norm(p - pos[0]) for p in pos) <= tilt_tol_rel * np.linalg.norm(pos[0]))
    if agree:
        return Pose(t_us, "ambiguous-tilt", ids, chosen[0], chosen[1], chosen[2], rest[0][2] if rest else None,
                    method, "two solutions fit equally; they agree on position and yaw, roll/pitch may be mirrored",
                    alternatives=rest)
    return Pose(t_us, "ambiguous", ids, chosen[0], chosen[1], chosen[2], rest[0][2] if rest else None, method,
                f"{len(tie)} solutions fit equally and disagree; no previous pose to choose by continuity",
                alternatives=rest)
