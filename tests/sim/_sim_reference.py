"""The simulator's code paths as main had them at 61a976f (before issue 13's speed-ups), verbatim but
for names: the tests patch them in and check that the simulator's output stays bit-identical.

Module name kept unique across test folders.
"""

from __future__ import annotations

import math

import numpy as np

from npulse.host.sim.props import crossing_events
from npulse.host.sim.optics import Camera
from npulse.host.sim.scene import Propellers
from npulse.host.sim.sensor import Sensor


def footprint_ref(self, uv: np.ndarray, scale: np.ndarray, active: np.ndarray):
    W, H = self.cam.width, self.cam.height
    M = uv.shape[0]
    parts = [self.relax]
    radii = np.zeros(self.P)
    for k in np.flatnonzero(active):
        u = uv[:, k, 0]
        v = uv[:, k, 1]
        if scale[:, k].max() <= 0:
            continue
        ui = int(np.clip(round(float(u.mean())), 0, W - 1))
        vi = int(np.clip(round(float(v.mean())), 0, H - 1))
        level = max(0.08 * self.bg[vi * W + ui], self.level_bw)
        r = self.psf.radius_for(float(scale[:, k].max()), level)
        radii[k] = r
        u0 = max(0, int(math.floor(u.min() - r)))
        u1 = min(W - 1, int(math.ceil(u.max() + r)))
        v0 = max(0, int(math.floor(v.min() - r)))
        v1 = min(H - 1, int(math.ceil(v.max() + r)))
        if u1 < u0 or v1 < v0:
            continue
        vv, uu = np.mgrid[v0:v1 + 1, u0:u1 + 1]
        uu = uu.ravel().astype(np.float64)
        vv = vv.ravel().astype(np.float64)
        d2 = np.min((uu[:, None] - u[None, :]) ** 2 + (vv[:, None] - v[None, :]) ** 2, axis=1)
        sel = d2 <= (r + 0.5) ** 2
        parts.append((vv[sel] * W + uu[sel]).astype(np.int64))
    idx = np.unique(np.concatenate(parts))
    amp = np.zeros((idx.size, self.P, M))
    if idx.size:
        pu = (idx % W).astype(np.float64)
        pv = (idx // W).astype(np.float64)
        for k in np.flatnonzero(radii > 0):
            dx = pu[:, None] - uv[None, :, k, 0]
            dy = pv[:, None] - uv[None, :, k, 1]
            f = self.psf.fraction(dx, dy) * scale[None, :, k]
            f[dx * dx + dy * dy > (radii[k] + 0.5) ** 2] = 0.0
            amp[:, k, :] = f
    return idx, amp


def disc_pixels_ref(cam: Camera, rayx: np.ndarray, rayy: np.ndarray, c: np.ndarray, a1: np.ndarray,
                a2: np.ndarray, nrm: np.ndarray, radius: float, hub: float):
    """Pixels whose ray hits the annulus hub..radius of a disc (centre c, axes a1, a2, normal nrm).

    Returns (pix, r, phi, lam) with lam the ray parameter (depth) at the hit.
    """
    ang = np.linspace(0, 2 * math.pi, 33)
    circ = c[None, :] + radius * (np.cos(ang)[:, None] * a1[None, :] + np.sin(ang)[:, None] * a2[None, :])
    if np.any(circ[:, 2] <= 0.05):
        return None
    uv, _ = cam.project(circ)
    u0 = max(0, int(math.floor(uv[:, 0].min())) - 1)
    u1 = min(cam.width - 1, int(math.ceil(uv[:, 0].max())) + 1)
    v0 = max(0, int(math.floor(uv[:, 1].min())) - 1)
    v1 = min(cam.height - 1, int(math.ceil(uv[:, 1].max())) + 1)
    if u1 < u0 or v1 < v0:
        return None
    vv, uu = np.mgrid[v0:v1 + 1, u0:u1 + 1]
    pix = (vv * cam.width + uu).ravel()
    rx = rayx[pix]
    ry = rayy[pix]
    denom = nrm[0] * rx + nrm[1] * ry + nrm[2]
    lam = (nrm @ c) / denom
    qx = lam * rx - c[0]
    qy = lam * ry - c[1]
    qz = lam - c[2]
    s1 = qx * a1[0] + qy * a1[1] + qz * a1[2]
    s2 = qx * a2[0] + qy * a2[1] + qz * a2[2]
    r = np.hypot(s1, s2)
    sel = (lam > 0) & (r >= hub) & (r <= radius)
    return pix[sel], r[sel], np.arctan2(s2[sel], s1[sel]), lam[sel]


def prop_events_ref(props: Propellers, R: np.ndarray, C: np.ndarray, cam: Camera, rayx: np.ndarray,
                rayy: np.ndarray, bg: np.ndarray, sensor: Sensor, t0_us: float, t1_us: float,
                rng: np.random.Generator, occluder=None):
    """Blade events whose blade entry lies in [t0, t1) (pose R, C held over the slice).

    ``occluder`` (issue 12, the dark airframe between the camera and the rotors): a function of
    pixel indices -> (coverage fraction b, frame/sky contrast c). A pixel sees the sky on 1 - b of
    its area and the frame on b: wholly covered pixels (b > 0.999) see no blade; else the blade
    hides part of the sky only, so the dip is ``-ln(1 - cov (1 - contrast) (1 - b) / (1 - b + b c))``
    and the pixel's luminance (its time constant) is ``sky (1 - b (1 - c))``."""
    p = sensor.p
    psi, rate = props.phase(t0_us * 1e-6)
    dt = (t1_us - t0_us) * 1e-6
    cols = {k: [] for k in ("pix", "entry", "D", "tau", "dwell", "lum")}
    for j in range(props.centers.shape[0]):
        c = C + R @ props.centers[j]
        hit = disc_pixels_ref(cam, rayx, rayy, c, R[:, 0], R[:, 1], R[:, 2], props.radius_m, props.hub_m)
        if hit is None or not hit[0].size:
            continue
        pix, r, phi, lam = hit
        share = None
        if occluder is not None:
            b, cfr = occluder(pix)
            keep = b <= 0.999
            pix, r, phi, lam, b = pix[keep], r[keep], phi[keep], lam[keep], b[keep]
            if not pix.size:
                continue
            share = (1.0 - b) / (1.0 - b + b * cfr)
            lum = bg[pix] * (1.0 - b * (1.0 - cfr))
        omega = 2 * math.pi * rate[j]
        period = 1.0 / (props.blades * rate[j])
        ds = lam / cam.f_px
        chord = props.chord(r)
        cov = np.minimum(1.0, chord / ds)
        w = (0.5 * chord + 0.5 * ds) / r
        dwell = 2 * w / omega
        first = np.mod(props.spin[j] * (phi - psi[j]) - w, 2 * math.pi / props.blades) / omega
        cnt = np.where(first < dt, np.floor((dt - first) / period) + 1, 0).astype(np.int64)
        tot = int(cnt.sum())
        if not tot:
            continue
        ii = np.repeat(np.arange(pix.size), cnt)
        k = np.arange(tot) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        P = pix[ii]
        if share is None:
            I = bg[P] + p.dark_cd
            cols["D"].append(-np.log1p(-cov[ii] * (1.0 - props.blade_contrast)))
        else:
            I = lum[ii] + p.dark_cd
            cols["D"].append(-np.log1p(-cov[ii] * (1.0 - props.blade_contrast) * share[ii]))
        cols["lum"].append(I)
        cols["pix"].append(P)
        cols["entry"].append(t0_us + (first[ii] + k * period) * 1e6)
        cols["tau"].append(p.tau_fo_us + p.k_pr_s * 1e6 / I)
        cols["dwell"].append(dwell[ii] * 1e6)
    if not cols["pix"]:
        return np.zeros(0, np.int64), np.zeros(0), np.zeros(0, np.int8)
    P = np.concatenate(cols["pix"])
    n = P.size
    I = np.concatenate(cols["lum"])
    sig = np.minimum(p.jitter_max_us, p.jitter_us * np.sqrt(p.jitter_ref_cd / I))
    args = (P, np.concatenate(cols["entry"]), np.concatenate(cols["D"]), np.concatenate(cols["tau"]),
            np.concatenate(cols["dwell"]), sensor.th_off[P], sensor.th_on[P], sig, rng.random(n),
            rng.integers(0, 1 << 62, n, dtype=np.int64).astype(np.uint64), p.latency_us, p.refractory_us)
    cap = 6 * n + 64
    while True:
        op = np.empty(cap, np.int64)
        ot = np.empty(cap)
        opp = np.empty(cap, np.int8)
        m = crossing_events(*args, op, ot, opp)
        if m >= 0:
            return op[:m], ot[:m], opp[:m]
        cap *= 4
