"""The hard UAV geometry (issue 12): a dark airframe (body, arms, motors) and LED mounts on it.

Rules (units: metres in the body frame, pixels in the image):

- The airframe is flat, in the body plane z = ``frame_z_m`` (body z points down, to the camera): a
  disc (the centre frame, radius ``body_r_m``), six arms (capsules of diameter ``arm_w_m`` from the
  centre to the motors) and six motor discs (radius ``motor_r_m``) under the rotors. Seen from the
  ground it is dark against the sky: luminance ``contrast`` times the sky's (``coverage`` gives the
  fraction of each pixel it covers; its edges move with the pose, so vibration and yaw make events).
  It sits between the camera and the rotors, so it hides the blades behind it (props.py).
- A LED mount is one of ``motor`` (on the underside of motor ``index``: the blades sweep round it),
  ``arm`` (under arm ``index``, ``gap_m`` nearer the centre than where the blade-tip circle crosses
  the arm: the tips pass ``gap_m`` beside the LED, in the body plane; ``side_m`` off the arm's axis,
  to the right seen from above: a LED on the axis has the arm between it and the nearest blade
  tips), ``edge`` (on the rim of the centre frame at
  ``angle_deg``). The LED sits ``led_dz_m`` below the frame plane and faces down.
- A mount may recess its LED in a hood: the emitter (a disc of radius ``EMITTER_R_M``) sits
  ``recess_m`` behind a round opening of radius ``aperture_m`` in the frame's dark shell. Seen at
  an angle theta from the body's down axis, the opening's image on the emitter plane is shifted by
  ``recess_m tan(theta)``: the LED's visible fraction is the overlap of the two discs over the
  emitter's area (``visible_fraction``). Level and under the camera the LED is whole; tilted (or off
  the optical axis) it is partly occluded.
- The blade-tip distance of a LED (``blade_gap_px``) is the image distance from the LED's image to
  the nearest point any blade sweeps that the camera sees (the projected annulus hub..tip of every
  rotor, less what the frame hides): 0 when a blade passes over the LED's pixel, the tip's distance
  when the LED is outside every disc.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numba import njit

EMITTER_R_M = 1.5e-3  # the LED's emitting dome seen from below (XP-E2 package 3.45 mm)


@dataclass(frozen=True)
class Mount:
    """Where one LED sits on the airframe (see the module docstring)."""

    kind: str  # "motor" | "arm" | "edge"
    index: int = 0  # motor / arm number (arm j at 30 + 60 j degrees from body x, clockwise seen from above)
    gap_m: float = 0.0  # arm: how far nearer the centre than the tip circle, along the arm
    angle_deg: float = 0.0  # edge: position on the rim (0 = body x, towards +y)
    side_m: float = 0.0  # arm / motor: offset across the arm (to +y when the arm points along +x)
    recess_m: float = 0.0  # hood depth (0: no hood)
    aperture_m: float = 0.0  # hood opening radius

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Airframe:
    """A hexarotor's dark frame and the four LED mounts (a scenario parameter, frozen)."""

    mounts: tuple[Mount, ...]
    body_r_m: float = 0.19  # centre frame (DJI M600-like: ~0.38 m across)
    arm_m: float = 0.567  # centre -> motor (as Propellers.hexarotor)
    arm_w_m: float = 0.03  # arm tube diameter
    motor_r_m: float = 0.03  # motor bell radius
    frame_z_m: float = 0.0  # frame plane (body z, down)
    led_dz_m: float = 0.02  # LEDs this far below the frame plane
    rotor_z_m: float = -0.06  # rotor plane (above the frame: motor height)
    rotor_r_m: float = 0.265  # blade-tip radius (as Propellers.hexarotor)
    contrast: float = 0.05  # frame / sky luminance: rho 0.25 x ground albedo 0.2 (as the blades)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["mounts"] = [m.to_dict() for m in self.mounts]
        return d

    def arm_angle(self, j: int) -> float:
        return math.radians(30.0 + 60.0 * j)

    def motor_centers(self) -> np.ndarray:
        a = np.radians(30.0 + 60.0 * np.arange(6))
        return np.column_stack((self.arm_m * np.cos(a), self.arm_m * np.sin(a), np.zeros(6)))

    def led_positions(self) -> np.ndarray:
        """(P, 3) body-frame LED positions from the mounts."""
        out = []
        z = self.frame_z_m + self.led_dz_m
        for m in self.mounts:
            if m.kind == "motor":
                a, r = self.arm_angle(m.index), self.arm_m
            elif m.kind == "arm":
                a, r = self.arm_angle(m.index), self.arm_m - self.rotor_r_m - m.gap_m
            elif m.kind == "edge":
                a, r = math.radians(m.angle_deg), self.body_r_m
            else:
                raise ValueError(f"unknown LED mount kind {m.kind!r} (motor, arm, edge)")
            out.append([r * math.cos(a) - m.side_m * math.sin(a), r * math.sin(a) + m.side_m * math.cos(a), z])
        return np.asarray(out, dtype=np.float64)

    def describe(self) -> dict:
        return {**self.to_dict(), "led_body_m": np.round(self.led_positions(), 6).tolist(),
                "rule": "flat dark frame (disc + 6 arm capsules + 6 motor discs) in the body plane "
                        "z = frame_z_m; coverage by signed distance, linear over one pixel; LEDs "
                        "led_dz_m below it; hooded LEDs: visible = overlap(emitter, opening shifted by "
                        "recess tan(view angle)) / emitter area"}

    # -- the silhouette ------------------------------------------------------------------------

    def signed_distance(self, bx: np.ndarray, by: np.ndarray) -> np.ndarray:
        """Signed distance (m, < 0 inside) of body-plane points to the frame's outline: the minimum
        over the centre disc, the arm capsules and the motor discs (numba kernel ``_sd_kernel``)."""
        bx = np.ascontiguousarray(bx, dtype=np.float64)
        by = np.ascontiguousarray(by, dtype=np.float64)
        out = np.empty(bx.shape)
        _sd_kernel(bx.ravel(), by.ravel(), self.body_r_m, np.ascontiguousarray(self.motor_centers()[:, :2]),
                   0.5 * self.arm_w_m, self.motor_r_m, out.ravel())
        return out

    def signed_distance_numpy(self, bx: np.ndarray, by: np.ndarray) -> np.ndarray:
        """The same in numpy (the reference the kernel is tested against)."""
        sd = np.hypot(bx, by) - self.body_r_m
        mc = self.motor_centers()
        hw = 0.5 * self.arm_w_m
        for j in range(6):
            cx, cy = mc[j, 0], mc[j, 1]
            L2 = cx * cx + cy * cy
            s = np.clip((bx * cx + by * cy) / L2, 0.0, 1.0)
            d_arm = np.hypot(bx - s * cx, by - s * cy) - hw
            d_mot = np.hypot(bx - cx, by - cy) - self.motor_r_m
            sd = np.minimum(sd, np.minimum(d_arm, d_mot))
        return sd

    def plane_hits(self, rayx: np.ndarray, rayy: np.ndarray, R: np.ndarray, C: np.ndarray):
        """Where the rays (normalised ``rayx``, ``rayy``, 1) meet the frame plane at pose (R, C):
        (body x, body y, depth lam) per ray."""
        nrm = R[:, 2]
        c = C + R[:, 2] * self.frame_z_m
        denom = nrm[0] * rayx + nrm[1] * rayy + nrm[2]
        lam = (nrm @ c) / denom
        qx = lam * rayx - C[0]
        qy = lam * rayy - C[1]
        qz = lam - C[2]
        bx = R[0, 0] * qx + R[1, 0] * qy + R[2, 0] * qz
        by = R[0, 1] * qx + R[1, 1] * qy + R[2, 1] * qz
        return bx, by, lam

    def visible_fraction(self, R: np.ndarray, C: np.ndarray, leds_cam: np.ndarray) -> np.ndarray:
        """(n, P) visible fraction of each LED's emitter (hoods; 1 for unhooded mounts).

        ``R`` (n, 3, 3), ``C`` (n, 3) poses, ``leds_cam`` (n, P, 3) LED positions (camera frame)."""
        n, P = leds_cam.shape[0], leds_cam.shape[1]
        out = np.ones((n, P))
        for k, m in enumerate(self.mounts):
            if m.recess_m <= 0:
                continue
            to_cam = -leds_cam[:, k, :]
            v = np.einsum("nji,nj->ni", R, to_cam)  # camera direction in the body frame
            # body z points down, towards the camera: the view angle is measured from -(-z) = +z
            vz = np.maximum(v[:, 2], 1e-9)
            shift = m.recess_m * np.hypot(v[:, 0], v[:, 1]) / vz
            out[:, k] = disc_overlap(EMITTER_R_M, m.aperture_m, shift) / (math.pi * EMITTER_R_M ** 2)
        return out


@njit(cache=True, nogil=True)
def _sd_kernel(bx, by, body_r, mc, hw, motor_r, out):
    for i in range(bx.shape[0]):
        x = bx[i]
        y = by[i]
        sd = math.hypot(x, y) - body_r
        for j in range(mc.shape[0]):
            cx = mc[j, 0]
            cy = mc[j, 1]
            s = (x * cx + y * cy) / (cx * cx + cy * cy)
            if s < 0.0:
                s = 0.0
            elif s > 1.0:
                s = 1.0
            d_arm = math.hypot(x - s * cx, y - s * cy) - hw
            d_mot = math.hypot(x - cx, y - cy) - motor_r
            d = d_arm if d_arm < d_mot else d_mot
            if d < sd:
                sd = d
        out[i] = sd


def disc_overlap(a: float, b: float, d: np.ndarray) -> np.ndarray:
    """Area of the intersection of discs of radii ``a`` and ``b`` whose centres are ``d`` apart."""
    d = np.asarray(d, dtype=np.float64)
    out = np.zeros_like(d)
    full = d <= abs(a - b)
    out[full] = math.pi * min(a, b) ** 2
    part = (~full) & (d < a + b)
    dp = np.maximum(d[part], 1e-15)
    ca = np.clip((dp * dp + a * a - b * b) / (2 * dp * a), -1.0, 1.0)
    cb = np.clip((dp * dp + b * b - a * a) / (2 * dp * b), -1.0, 1.0)
    out[part] = (a * a * np.arccos(ca) + b * b * np.arccos(cb)
                 - 0.5 * np.sqrt(np.maximum(0.0, (-dp + a + b) * (dp + a - b) * (dp - a + b) * (dp + a + b))))
    return out


def pixel_coverage(frame: Airframe, rayx: np.ndarray, rayy: np.ndarray, R: np.ndarray, C: np.ndarray,
                   f_px: float) -> np.ndarray:
    """Coverage in [0, 1] of the pixels with rays (rayx, rayy) by the frame at pose (R, C): the
    signed distance of the ray's hit to the outline, in pixels (metres x f_px / depth), sets it
    linearly (1 half a pixel inside, 0 half a pixel outside: a straight edge's area over a pixel)."""
    bx, by, lam = frame.plane_hits(rayx, rayy, R, C)
    sd_px = frame.signed_distance(bx, by) * f_px / np.maximum(lam, 1e-9)
    cov = np.clip(0.5 - sd_px, 0.0, 1.0)
    cov[lam <= 0] = 0.0
    return cov


def signed_distance_px(frame: Airframe, rayx, rayy, R, C, f_px: float) -> np.ndarray:
    """Signed distance (pixels, < 0 inside) of the pixels' centres to the frame's image outline."""
    bx, by, lam = frame.plane_hits(rayx, rayy, R, C)
    sd = frame.signed_distance(bx, by) * f_px / np.maximum(lam, 1e-9)
    sd[lam <= 0] = 1e9
    return sd


def blade_gap_px(cam, props, R: np.ndarray, C: np.ndarray, led_uv: np.ndarray, samples: int = 360,
                 frame: Airframe | None = None) -> np.ndarray:
    """(n, P) image distance (px) from each LED's image to the nearest point a blade sweeps.

    For every rotor the tip and hub circles are projected (``samples`` points each); a LED whose ray
    meets the rotor plane inside the annulus hub..tip gets 0, else the distance to the nearest point
    of the two projected circles. With ``frame``, points the frame hides (it is in front of the
    rotors) do not count. Minimum over the rotors. ``R`` (n, 3, 3), ``C`` (n, 3), ``led_uv`` (n, P, 2)."""
    n, P = led_uv.shape[0], led_uv.shape[1]
    ang = np.linspace(0.0, 2 * math.pi, samples, endpoint=False)
    ca, sa = np.cos(ang), np.sin(ang)
    best = np.full((n, P), np.inf)
    ux, uy = cam.undistort(led_uv[..., 0].ravel(), led_uv[..., 1].ravel())
    ux = ux.reshape(n, P)
    uy = uy.reshape(n, P)
    for j in range(props.centers.shape[0]):
        cb = props.centers[j]
        c = C + np.einsum("nij,j->ni", R, cb)  # (n, 3) rotor centre, camera frame
        a1, a2, nrm = R[:, :, 0], R[:, :, 1], R[:, :, 2]
        d_ring = []
        for rad in (props.radius_m, props.hub_m):
            pts = (c[:, None, :] + rad * (ca[None, :, None] * a1[:, None, :] + sa[None, :, None] * a2[:, None, :]))
            uv, _ = cam.project(pts)  # (n, S, 2)
            d = np.sqrt(((led_uv[:, :, None, :] - uv[:, None, :, :]) ** 2).sum(-1))  # (n, P, S)
            if frame is not None:
                for i in range(n):
                    x, y = pts[i, :, 0] / pts[i, :, 2], pts[i, :, 1] / pts[i, :, 2]
                    hid = signed_distance_px(frame, x, y, R[i], C[i], cam.f_px) < 0
                    d[i, :, hid] = np.inf
            d_ring.append(d.min(-1))
        # is the LED's ray inside the annulus on the rotor plane?
        denom = nrm[:, 0, None] * ux + nrm[:, 1, None] * uy + nrm[:, 2, None]
        lam = np.einsum("ni,ni->n", nrm, c)[:, None] / denom
        qx = lam * ux - c[:, 0, None]
        qy = lam * uy - c[:, 1, None]
        qz = lam - c[:, 2, None]
        s1 = qx * a1[:, 0, None] + qy * a1[:, 1, None] + qz * a1[:, 2, None]
        s2 = qx * a2[:, 0, None] + qy * a2[:, 1, None] + qz * a2[:, 2, None]
        r = np.hypot(s1, s2)
        inside = (lam > 0) & (r >= props.hub_m) & (r <= props.radius_m)
        if frame is not None:  # the blade behind the LED's own pixel is hidden where the frame is
            for i in range(n):
                inside[i] &= signed_distance_px(frame, ux[i], uy[i], R[i], C[i], cam.f_px) >= 0
        d = np.where(inside, 0.0, np.minimum(d_ring[0], d_ring[1]))
        best = np.minimum(best, d)
    return best
