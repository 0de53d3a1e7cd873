"""Camera geometry (pinhole + radial distortion), the LED point-spread function and photometry.

Units: metres, radians, pixels; luminance in cd/m^2 (a pixel's value is the luminance of an
extended surface that would give it the same photocurrent: "cd/m^2 equivalent").

Camera frame: x right, y down, z forward (optical axis). Pixel (u, v) = (column, row) with the
centre of pixel (0, 0) at (0, 0); the principal point is the image centre ((W-1)/2, (H-1)/2).
Distortion (Brown, radial only): x_d = x (1 + k1 r^2 + k2 r^4) on normalised coordinates.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy.special import erf

PIXEL_PITCH_M = 4.86e-6
IMX636_WIDTH = 1280
IMX636_HEIGHT = 720


@dataclass(frozen=True)
class Camera:
    """An IMX636 (1280x720, 4.86 µm pixels) behind a lens of focal length ``f_mm``."""

    f_mm: float = 16.0
    f_number: float = 1.4
    k1: float = -0.02
    k2: float = 0.0
    width: int = IMX636_WIDTH
    height: int = IMX636_HEIGHT
    pitch_m: float = PIXEL_PITCH_M

    @property
    def f_px(self) -> float:
        return self.f_mm * 1e-3 / self.pitch_m

    @property
    def cx(self) -> float:
        return (self.width - 1) / 2.0

    @property
    def cy(self) -> float:
        return (self.height - 1) / 2.0

    @property
    def pixel_solid_angle(self) -> float:
        """Solid angle (sr) one pixel sees on the optical axis."""
        return (self.pitch_m / (self.f_mm * 1e-3)) ** 2

    def matrix(self) -> list[list[float]]:
        f = self.f_px
        return [[f, 0.0, self.cx], [0.0, f, self.cy], [0.0, 0.0, 1.0]]

    def to_dict(self) -> dict:
        d = asdict(self)
        d.update(f_px=self.f_px, cx=self.cx, cy=self.cy, K=self.matrix(),
                 distortion_model="radial k1,k2 (Brown) on normalised coordinates",
                 distortion=[self.k1, self.k2, 0.0, 0.0, 0.0])
        return d

    def project(self, pts_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Project camera-frame points (..., 3) to pixels (..., 2); also return cos(field angle)."""
        p = np.asarray(pts_cam, dtype=np.float64)
        z = p[..., 2]
        xn = p[..., 0] / z
        yn = p[..., 1] / z
        r2 = xn * xn + yn * yn
        g = 1.0 + self.k1 * r2 + self.k2 * r2 * r2
        uv = np.stack((self.cx + self.f_px * xn * g, self.cy + self.f_px * yn * g), axis=-1)
        cos_field = 1.0 / np.sqrt(1.0 + r2)
        return uv, cos_field

    def undistort(self, u: np.ndarray, v: np.ndarray, iters: int = 8) -> tuple[np.ndarray, np.ndarray]:
        """Normalised undistorted coordinates of pixels (fixed-point iteration)."""
        xd = (np.asarray(u, dtype=np.float64) - self.cx) / self.f_px
        yd = (np.asarray(v, dtype=np.float64) - self.cy) / self.f_px
        x, y = xd.copy(), yd.copy()
        for _ in range(iters):
            r2 = x * x + y * y
            g = 1.0 + self.k1 * r2 + self.k2 * r2 * r2
            x = xd / g
            y = yd / g
        return x, y


@dataclass(frozen=True)
class PSF:
    """Point-spread function: a pixel-integrated Gaussian core plus a power-law halo.

    ``core_sigma_px``: the core (defocus, aberrations; the Airy disc of an F1.4 lens is far below
    one 4.86 µm pixel). ``halo_fraction`` of the flux goes into a halo (lens scatter, flare, the
    blooming of bright sources) with density proportional to ``(1 + (r/halo_r_px)^2)^(-alpha/2)``
    (alpha > 2), normalised. Beyond ``max_radius_px`` the halo is not simulated.
    """

    core_sigma_px: float = 0.7
    halo_fraction: float = 0.005
    halo_r_px: float = 1.5
    halo_alpha: float = 3.5
    max_radius_px: int = 40

    def halo_density(self, r2: np.ndarray) -> np.ndarray:
        a = self.halo_alpha
        rh2 = self.halo_r_px ** 2
        return self.halo_fraction * (a - 2.0) / (2.0 * math.pi * rh2) * (1.0 + r2 / rh2) ** (-a / 2.0)

    def fraction(self, dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
        """Fraction of the source flux falling on the pixel whose centre is (dx, dy) from it."""
        s = math.sqrt(2.0) * self.core_sigma_px
        gx = 0.5 * (erf((dx + 0.5) / s) - erf((dx - 0.5) / s))
        gy = 0.5 * (erf((dy + 0.5) / s) - erf((dy - 0.5) / s))
        return (1.0 - self.halo_fraction) * gx * gy + self.halo_density(dx * dx + dy * dy)

    def radius_for(self, peak_scale: float, level: float) -> int:
        """Smallest radius (px) beyond which ``peak_scale * fraction < level`` (capped)."""
        if peak_scale <= level or level <= 0:
            return 2
        # the halo dominates far out: solve halo_density(r^2) * scale = level
        a = self.halo_alpha
        rh2 = self.halo_r_px ** 2
        c = self.halo_fraction * (a - 2.0) / (2.0 * math.pi * rh2)
        if c * peak_scale <= level:
            r_halo = 0.0
        else:
            r_halo = math.sqrt(max(0.0, ((c * peak_scale / level) ** (2.0 / a) - 1.0) * rh2))
        # the core: Gaussian tail
        s = self.core_sigma_px
        ratio = peak_scale / level
        r_core = s * math.sqrt(2.0 * math.log(ratio)) + 1.0 if ratio > 1 else 1.0
        return int(min(self.max_radius_px, math.ceil(max(r_halo, r_core, 1.5))))


def lambertian(cos_emit: np.ndarray) -> np.ndarray:
    return np.clip(cos_emit, 0.0, None)


def point_source_scale(intensity_cd: np.ndarray, distance_m: np.ndarray, cos_field: np.ndarray,
                       cam: Camera, transmission: float = 1.0) -> np.ndarray:
    """Luminance-equivalent (cd/m^2) of a pixel that receives ALL of a point source's flux.

    The pixel value of a pixel receiving fraction ``psf.fraction`` is this times the fraction.
    Derivation: an extended surface of luminance L sends ``L * Omega_px * A`` to the aperture A
    through one pixel; a point source of intensity I at distance d sends ``I * A / d^2``. Natural
    vignetting cos^4 of the field angle applies to both, hence the factor.
    """
    return (transmission * np.asarray(intensity_cd) * np.asarray(cos_field) ** 4
            / (np.asarray(distance_m) ** 2 * cam.pixel_solid_angle))
