"""Backgrounds and the mains-lamp flicker (a statistically equivalent per-pixel event sampler).

Background: a static luminance image (cd/m^2 equivalent), either uniform (the overcast sky,
optionally with a gentle gradient) or a log-normal texture (a room, a daylit yard) with spatial
correlation on two scales. Natural vignetting (cos^4 of the field angle) is applied.

Flicker: lamps on 50 Hz mains flicker at 100 Hz. A pixel lit by luminance B with a lamp share w
sees B (1 + m w cos(2 pi f t)); in log space a sinusoid of peak-to-peak A = ln((1+mw)/(1-mw)),
attenuated and delayed by the pixel's two low-pass stages (time constants k/B and tau_fo). A DVS
pixel in steady periodic drive with A >= theta fires about A/theta ON events on each rise and
A/theta OFF events on each fall, at the phases where the sinusoid crosses the reference ladder; a
pixel with A < theta fires at most once and then stays silent. The sampler precomputes every
active pixel's event phases once (a template) and replays them each cycle with timestamp jitter,
which is exact for the steady state and costs O(events).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter

from .optics import Camera


def vignetting(cam: Camera) -> np.ndarray:
    v, u = np.mgrid[0:cam.height, 0:cam.width]
    x, y = cam.undistort(u.ravel(), v.ravel())
    return (1.0 / (1.0 + x * x + y * y)) ** 2  # cos^4


def texture(cam: Camera, rng: np.random.Generator, mean_cd: float, sigma_log: float,
            scales_px=(2.0, 25.0)) -> np.ndarray:
    """Log-normal luminance texture (flat, length H*W), mean ``mean_cd`` before vignetting."""
    H, W = cam.height, cam.width
    g = np.zeros((H, W))
    for i, s in enumerate(scales_px):
        n = gaussian_filter(rng.standard_normal((H, W)), s, mode="wrap")
        n /= n.std() + 1e-12
        g += n * (0.7 if i == 0 else 0.7)
    g /= g.std() + 1e-12
    img = np.exp(sigma_log * g - 0.5 * sigma_log ** 2) * mean_cd
    return img.ravel()


def smooth_field(cam: Camera, rng: np.random.Generator, lo: float, hi: float, scale_px: float = 80.0) -> np.ndarray:
    """A smooth random field with values in [lo, hi] (flat)."""
    n = gaussian_filter(rng.standard_normal((cam.height, cam.width)), scale_px, mode="wrap")
    n = (n - n.min()) / (n.max() - n.min() + 1e-12)
    return (lo + (hi - lo) * n).ravel()


@dataclass
class FlickerTemplate:
    pix: np.ndarray  # (E,) int64
    phase: np.ndarray  # (E,) cycle fraction in [0, 1)
    pol: np.ndarray  # (E,) int8
    sigma_us: np.ndarray  # (E,) timestamp jitter
    freq_hz: float
    active_pixels: int

    @property
    def events_per_cycle(self) -> int:
        return int(self.pix.shape[0])


def flicker_template(bg: np.ndarray, share: np.ndarray, depth: float, freq_hz: float,
                     th_on: np.ndarray, th_off: np.ndarray, k_s: float, tau_fo_us: float,
                     jitter_us: float, jitter_ref_cd: float, jitter_max_us: float,
                     rng: np.random.Generator) -> FlickerTemplate:
    """Event phases of every pixel under lamp flicker (see the module docstring)."""
    m = np.clip(depth * share, 0.0, 0.95)
    A = np.log((1 + m) / (1 - m))
    w = 2 * math.pi * freq_hz
    tau1 = k_s / bg
    tau2 = tau_fo_us * 1e-6
    g = 1.0 / np.sqrt((1 + (w * tau1) ** 2) * (1 + (w * tau2) ** 2))
    A = A * g
    lag = (np.arctan(w * tau1) + np.arctan(w * tau2)) / (2 * math.pi)
    n_on = np.where(A >= th_on, np.floor(A / th_on + rng.random(A.shape)), 0).astype(np.int64)
    n_off = np.where(A >= th_off, np.floor(A / th_off + rng.random(A.shape)), 0).astype(np.int64)
    n_on = np.minimum(n_on, 8)
    n_off = np.minimum(n_off, 8)
    act = np.flatnonzero((n_on + n_off) > 0)
    sig_pix = np.minimum(jitter_max_us, jitter_us * np.sqrt(jitter_ref_cd / bg[act])) + 30.0
    pix_l, ph_l, pol_l, sig_l = [], [], [], []
    for pol, n in ((1, n_on[act]), (0, n_off[act])):
        tot = int(n.sum())
        if not tot:
            continue
        p = np.repeat(act, n)
        s = np.repeat(sig_pix, n)
        start = np.repeat(np.cumsum(n) - n, n)
        j = np.arange(tot) - start
        nn = np.repeat(n, n)
        off = np.repeat(rng.random(len(act)), n)
        amp = np.repeat(A[act], n)
        # levels of the reference ladder inside the swing, measured from the trough (ON) or peak (OFF)
        lvl = np.clip((j + off) / nn, 1e-6, 1 - 1e-6)
        phi = np.arccos(1.0 - 2.0 * lvl) / (2 * math.pi)  # 0..0.5: rising half from the trough
        if pol == 0:
            phi = phi + 0.5
        pix_l.append(p)
        ph_l.append((phi + lag[p] + 0.5) % 1.0)  # the lamp's trough is at phase 0.5 of cos
        pol_l.append(np.full(tot, pol, dtype=np.int8))
        sig_l.append(s)
        del amp
    if not pix_l:
        z = np.zeros(0)
        return FlickerTemplate(z.astype(np.int64), z, z.astype(np.int8), z, freq_hz, 0)
    return FlickerTemplate(np.concatenate(pix_l), np.concatenate(ph_l), np.concatenate(pol_l),
                           np.concatenate(sig_l), freq_hz, int(len(act)))


def flicker_events(tpl: FlickerTemplate, t0_us: float, t1_us: float, lat0_us: float,
                   rng: np.random.Generator):
    """Flicker events with nominal time in [t0, t1): (pix, t_us float, pol)."""
    if tpl.events_per_cycle == 0:
        return np.zeros(0, np.int64), np.zeros(0), np.zeros(0, np.int8)
    period = 1e6 / tpl.freq_hz
    c0 = math.floor(t0_us / period) - 1
    c1 = math.ceil(t1_us / period) + 1
    out_p, out_t, out_s = [], [], []
    for c in range(c0, c1):
        t = (c + tpl.phase) * period
        sel = np.flatnonzero((t >= t0_us) & (t < t1_us))
        if not sel.size:
            continue
        z = np.clip(rng.standard_normal(sel.size), -3, 3)
        d = np.maximum(lat0_us + tpl.sigma_us[sel] * z, 0.0)
        out_p.append(tpl.pix[sel])
        out_t.append(t[sel] + d)
        out_s.append(tpl.pol[sel])
    if not out_p:
        return np.zeros(0, np.int64), np.zeros(0), np.zeros(0, np.int8)
    return np.concatenate(out_p), np.concatenate(out_t), np.concatenate(out_s)
