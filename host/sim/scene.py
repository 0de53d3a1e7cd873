"""Scene geometry and motion: the LED rigs (lab panel, UAV kite), the UAV's motion, propellers.

Frames. Camera frame: x right, y down, z along the optical axis (for the UAV scenes the camera on
its tripod looks straight up, so z points to the sky). A rig's body frame: x forward, y right,
z down (aerospace convention); the LEDs lie in the plane z = ``led_z`` and face +z (down, towards
the camera). A pose is (R, C): camera-frame point = C + R @ body point.

Everything is a deterministic function of time and of parameters drawn once from the scenario's
random generator, so the ground truth can be sampled at any rate independently of the events.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

# R0 maps body (x fwd, y right, z down) to the camera frame when the body is level above an
# upward-looking camera: body x -> camera x, body y -> camera -y, body z (down) -> camera -z.
R_LEVEL = np.diag([1.0, -1.0, -1.0])


def rot_x(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]], dtype=np.float64)


def rot_y(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], dtype=np.float64)


def rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=np.float64)


def panel_leds(width_m: float = 0.12, height_m: float = 0.11) -> np.ndarray:
    """The lab panel: LEDs 1-4 at the corners of a width x height rectangle (clockwise from
    front-left), in the body frame (x forward = up in the image, y right)."""
    w, h = width_m / 2, height_m / 2
    return np.array([[h, -w, 0.0], [h, w, 0.0], [-h, w, 0.0], [-h, -w, 0.0]])


def kite_leds(long_diag_m: float = 0.56, short_diag_m: float = 0.30, split: float = 0.36) -> np.ndarray:
    """The UAV kite: the long diagonal along body x, cut by the short one at ``split`` of its
    length from the rear vertex (a kite, not a rhombus: no rotational ambiguity). LED 1 front,
    2 right, 3 rear, 4 left; the origin is the body centre (centroid of the 4 vertices)."""
    L, S = long_diag_m, short_diag_m
    front = L * (1 - split)
    rear = -L * split
    pts = np.array([[front, 0.0, 0.0], [0.0, S / 2, 0.0], [rear, 0.0, 0.0], [0.0, -S / 2, 0.0]])
    pts[:, 0] -= pts[:, 0].mean()
    return pts


@dataclass
class Sinusoids:
    """A sum of sinusoids (amplitude, frequency Hz, phase) per output dimension."""

    amp: np.ndarray  # (D, n)
    freq: np.ndarray
    phase: np.ndarray

    @classmethod
    def draw(cls, rng: np.random.Generator, dims: int, n: int, amp: float | np.ndarray,
             fmin: float, fmax: float) -> "Sinusoids":
        amp = np.broadcast_to(np.asarray(amp, dtype=np.float64), (dims,))
        f = np.exp(rng.uniform(math.log(fmin), math.log(fmax), (dims, n)))
        w = rng.uniform(0.5, 1.0, (dims, n))
        w /= np.sqrt(np.sum(w * w, axis=1, keepdims=True))
        return cls(amp[:, None] * w * math.sqrt(2.0), f, rng.uniform(0, 2 * math.pi, (dims, n)))

    def __call__(self, t_s: np.ndarray) -> np.ndarray:
        """Values at times t (s): shape (len(t), D)."""
        t = np.asarray(t_s, dtype=np.float64)[:, None, None]
        return np.sum(self.amp * np.sin(2 * math.pi * self.freq * t + self.phase), axis=2)

    def to_dict(self) -> dict:
        return {"amp": self.amp.tolist(), "freq_hz": self.freq.tolist(), "phase": self.phase.tolist()}


@dataclass
class StaticRig:
    """A rig at a fixed pose (the lab panel on its stand), facing the camera."""

    center: np.ndarray  # camera frame (m)
    R: np.ndarray  # body -> camera

    def pose(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = len(np.atleast_1d(t_s))
        return np.broadcast_to(self.R, (n, 3, 3)).copy(), np.broadcast_to(self.center, (n, 3)).copy()

    def describe(self) -> dict:
        return {"type": "static", "center_m": self.center.tolist(), "R": self.R.tolist()}


@dataclass
class HoverMotion:
    """A hovering UAV: slow drift, altitude wander, yaw rotation, tilt, and vibration.

    Camera-frame centre C(t) = (x0, y0, altitude) + drift(t) + vibration(t); attitude R(t) =
    R_LEVEL @ Rz(yaw(t)) @ Ry(pitch(t)) @ Rx(roll(t)), yaw(t) = yaw0 + yaw_rate t + slow wander.
    """

    center0: np.ndarray
    yaw0: float
    yaw_rate: float  # rad/s
    drift: Sinusoids  # 3 dims, m
    yaw_wander: Sinusoids  # 1 dim, rad
    tilt: Sinusoids  # 2 dims (roll, pitch), rad
    vib_pos: Sinusoids  # 3 dims, m
    vib_ang: Sinusoids  # 3 dims (roll, pitch, yaw), rad

    @classmethod
    def draw(cls, rng: np.random.Generator, altitude_m: float, drift_m: float, alt_wander_m: float,
             yaw_rate_dps: float, tilt_deg: float, vib_mm: float, vib_deg: float,
             vib_hz: tuple[float, float]) -> "HoverMotion":
        x0, y0 = rng.uniform(-0.3, 0.3, 2)
        center0 = np.array([x0, y0, altitude_m])
        drift = Sinusoids.draw(rng, 3, 3, [drift_m, drift_m * 0.6, alt_wander_m], 0.02, 0.2)
        yaw_rate = math.radians(yaw_rate_dps) * rng.choice([-1.0, 1.0]) * rng.uniform(0.6, 1.0)
        return cls(center0, rng.uniform(-math.pi, math.pi), yaw_rate, drift,
                   Sinusoids.draw(rng, 1, 2, math.radians(5.0), 0.03, 0.15),
                   Sinusoids.draw(rng, 2, 3, math.radians(tilt_deg), 0.1, 0.8),
                   Sinusoids.draw(rng, 3, 4, vib_mm * 1e-3, *vib_hz),
                   Sinusoids.draw(rng, 3, 4, math.radians(vib_deg), *vib_hz))

    def angles(self, t_s: np.ndarray) -> np.ndarray:
        """(roll, pitch, yaw) in rad, shape (n, 3)."""
        t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
        tl = self.tilt(t)
        va = self.vib_ang(t)
        yaw = self.yaw0 + self.yaw_rate * t + self.yaw_wander(t)[:, 0] + va[:, 2]
        return np.column_stack((tl[:, 0] + va[:, 0], tl[:, 1] + va[:, 1], yaw))

    def pose(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
        C = self.center0[None, :] + self.drift(t) + self.vib_pos(t)
        ang = self.angles(t)
        R = np.empty((len(t), 3, 3))
        for i, (r, p, y) in enumerate(ang):
            R[i] = R_LEVEL @ rot_z(y) @ rot_y(p) @ rot_x(r)
        return R, C

    def describe(self) -> dict:
        return {"type": "hover", "center0_m": self.center0.tolist(), "yaw0_rad": self.yaw0,
                "yaw_rate_rad_s": self.yaw_rate, "drift": self.drift.to_dict(),
                "yaw_wander": self.yaw_wander.to_dict(), "tilt": self.tilt.to_dict(),
                "vibration_position": self.vib_pos.to_dict(),
                "vibration_angle": self.vib_ang.to_dict()}


@dataclass
class Propellers:
    """Hexarotor propellers (body frame): centres, radius, blade chord, speed, spin direction.

    Blade b of rotor j has angle psi_j(t) + b pi in the rotor plane (body axes x, y), with
    psi_j(t) = psi0_j + spin_j 2 pi (rps_j t + wobble_j(t)).
    """

    centers: np.ndarray  # (6, 3) body frame
    radius_m: float
    hub_m: float
    chord_root_m: float
    chord_tip_m: float
    rps: np.ndarray  # (6,)
    spin: np.ndarray  # (6,) +-1
    psi0: np.ndarray
    wobble_amp: np.ndarray  # revolutions
    wobble_hz: np.ndarray
    blade_contrast: float  # blade luminance / sky luminance
    blades: int = 2

    @classmethod
    def hexarotor(cls, rng: np.random.Generator, arm_m: float = 0.567, z_m: float = -0.18,
                  radius_m: float = 0.265, rps_range=(80.0, 120.0), blade_contrast: float = 0.3) -> "Propellers":
        ang = np.radians(30.0 + 60.0 * np.arange(6))
        centers = np.column_stack((arm_m * np.cos(ang), arm_m * np.sin(ang), np.full(6, z_m)))
        return cls(centers, radius_m, 0.035, 0.055, 0.028, rng.uniform(*rps_range, 6),
                   np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0]), rng.uniform(0, 2 * math.pi, 6),
                   rng.uniform(0.2, 0.6, 6), rng.uniform(0.2, 0.6, 6), blade_contrast)

    def chord(self, r: np.ndarray) -> np.ndarray:
        x = np.clip((r - self.hub_m) / (self.radius_m - self.hub_m), 0.0, 1.0)
        return self.chord_root_m + (self.chord_tip_m - self.chord_root_m) * x

    def phase(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """(psi_j(t) in rad, instantaneous rev/s) for every rotor."""
        w = 2 * math.pi * self.wobble_hz
        rev = self.rps * t_s + self.wobble_amp * np.sin(w * t_s)
        rate = self.rps + self.wobble_amp * w * np.cos(w * t_s)
        return self.psi0 + self.spin * 2 * math.pi * rev, rate

    def describe(self) -> dict:
        return {"centers_body_m": self.centers.tolist(), "radius_m": self.radius_m, "hub_m": self.hub_m,
                "chord_root_m": self.chord_root_m, "chord_tip_m": self.chord_tip_m,
                "rps": self.rps.tolist(), "spin": self.spin.tolist(), "psi0_rad": self.psi0.tolist(),
                "wobble_rev": self.wobble_amp.tolist(), "wobble_hz": self.wobble_hz.tolist(),
                "blade_contrast": self.blade_contrast, "blades": self.blades}


@dataclass
class Rig:
    """LEDs on a moving body: positions and normals (body frame) plus a motion model."""

    leds_body: np.ndarray  # (P, 3)
    normal_body: np.ndarray  # (3,)
    motion: object  # StaticRig | HoverMotion
    led_cd: float  # on-axis luminous intensity of one LED (cd)
    props: Propellers | None = None
    extra: dict = field(default_factory=dict)

    def led_camera(self, t_s: np.ndarray):
        """LED positions (n, P, 3) and emission cosines (n, P) towards the camera at times t."""
        R, C = self.motion.pose(t_s)
        pts = C[:, None, :] + np.einsum("nij,pj->npi", R, self.leds_body)
        nrm = np.einsum("nij,j->ni", R, self.normal_body)
        to_cam = -pts / np.linalg.norm(pts, axis=2, keepdims=True)
        cos_emit = np.einsum("npi,ni->np", to_cam, nrm)
        return pts, cos_emit
