"""Propeller blade events: an analytic per-pixel sampler (vectorised numpy).

Every pixel whose ray meets a rotor disc (exact ray/plane intersection through the lens model) is
crossed by a blade twice per revolution. While covered it sees the blade (luminance ``contrast``
times the sky's) instead of the sky: a log dip of depth ``D = -ln(1 - cov (1 - contrast))``,
``cov`` = min(1, chord / pixel footprint). Through the pixel's low-pass stages (effective time
constant tau_fo + k / I_sky) a dip of duration ``dwell`` reaches ``D (1 - exp(-dwell/tau))``.
The pixel fires OFF events as the blade enters (at the times the exponential response crosses
the threshold ladder) and ON events as it leaves.

The refractory period is applied exactly: after an event the pixel is blind for ``refractory_us``
and its reference then restarts from the current level (numba kernel ``crossing_events``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .optics import Camera
from .scene import Propellers
from .pixel import hash_normal
from .sensor import Sensor


def disc_pixels(cam: Camera, rayx: np.ndarray, rayy: np.ndarray, c: np.ndarray, a1: np.ndarray,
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
    # the ray/plane algebra per pixel of the box in one pass (disc_candidates); hypot and arctan2
    # (numpy's, as before) only on the pixels that may be inside the annulus
    pix, lam, s1, s2 = disc_candidates(u0, u1, v0, v1, cam.width, rayx, rayy, float(nrm @ c), nrm, c, a1, a2,
                                       radius * (1.0 + 1e-6), hub * (1.0 - 1e-6))
    r = np.hypot(s1, s2)
    sel = (r >= hub) & (r <= radius)
    return pix[sel], r[sel], np.arctan2(s2[sel], s1[sel]), lam[sel]


@njit(cache=True, nogil=True, error_model="numpy")
def disc_candidates(u0, u1, v0, v1, width, rayx, rayy, nc, nrm, c, a1, a2, r_hi, r_lo):
    """Pixels of the box u0..u1 x v0..v1 (row-major) in front of the camera (lam > 0) whose in-plane
    radius may lie in [r_lo, r_hi] (tested on s1^2 + s2^2; the caller keeps hub <= hypot <= radius
    with r_lo, r_hi a margin outside), with lam, s1, s2 as the numpy expressions of disc_pixels."""
    nmax = (v1 - v0 + 1) * (u1 - u0 + 1)
    pix = np.empty(nmax, np.int64)
    lam_o = np.empty(nmax)
    s1_o = np.empty(nmax)
    s2_o = np.empty(nmax)
    hi2 = r_hi * r_hi
    lo2 = r_lo * r_lo
    n = 0
    for vi in range(v0, v1 + 1):
        for ui in range(u0, u1 + 1):
            p = vi * width + ui
            rx = rayx[p]
            ry = rayy[p]
            denom = nrm[0] * rx + nrm[1] * ry + nrm[2]
            lam = nc / denom
            qx = lam * rx - c[0]
            qy = lam * ry - c[1]
            qz = lam - c[2]
            s1 = qx * a1[0] + qy * a1[1] + qz * a1[2]
            s2 = qx * a2[0] + qy * a2[1] + qz * a2[2]
            q2 = s1 * s1 + s2 * s2
            if lam > 0 and q2 <= hi2 and q2 >= lo2:
                pix[n] = p
                lam_o[n] = lam
                s1_o[n] = s1
                s2_o[n] = s2
                n += 1
    return pix[:n], lam_o[:n], s1_o[:n], s2_o[:n]



@njit(cache=True, nogil=True)
def crossing_events(pix, entry, D, tau, dwell, th_off, th_on, sig, u0, seeds, lat0, refr,
                    out_pix, out_t, out_p):
    """Events of blade crossings. Per crossing: dip V(s) = D (1 - exp(-s/tau)) while covered
    (0 <= s < dwell), then V_d exp(-(s - dwell)/tau). Returns the count or -1 if out is full."""
    n = pix.shape[0]
    cap = out_t.shape[0]
    m = 0
    for i in range(n):
        Di = D[i]
        ti = tau[i]
        dw = dwell[i]
        Vd = Di * (1.0 - math.exp(-dw / ti))
        ref = (u0[i] - 0.5) * 0.5 * th_off[i]
        blind = -1.0
        k = 0
        # phase A: covered, the dip grows (OFF events)
        while k < 16:
            lvl = ref + th_off[i]
            if lvl >= Vd:
                break
            s = 0.0 if lvl <= 0.0 else -ti * math.log(1.0 - lvl / Di)
            if s < blind:
                if blind >= dw:
                    break
                ref = Di * (1.0 - math.exp(-blind / ti))
                continue
            if m >= cap:
                return -1
            z = hash_normal(seeds[i], 0, k)
            if z > 3.0:
                z = 3.0
            elif z < -3.0:
                z = -3.0
            d = lat0 + sig[i] * z
            out_pix[m] = pix[i]
            out_t[m] = entry[i] + s + (d if d > 0.0 else 0.0)
            out_p[m] = 0
            m += 1
            k += 1
            ref = lvl
            blind = s + refr
            if blind < dw:
                ref = Di * (1.0 - math.exp(-blind / ti))
            else:
                break
        # phase B: uncovered, the dip decays (ON events)
        if blind > dw:
            ref = Vd * math.exp(-(blind - dw) / ti)
        while k < 24:
            lvl = ref - th_on[i]
            if lvl <= 1e-3:
                break
            s = dw + ti * math.log(Vd / lvl)
            if s < blind:
                s = blind
            if m >= cap:
                return -1
            z = hash_normal(seeds[i], 1, k)
            if z > 3.0:
                z = 3.0
            elif z < -3.0:
                z = -3.0
            d = lat0 + sig[i] * z
            out_pix[m] = pix[i]
            out_t[m] = entry[i] + s + (d if d > 0.0 else 0.0)
            out_p[m] = 1
            m += 1
            k += 1
            blind = s + refr
            ref = Vd * math.exp(-(blind - dw) / ti)
    return m


def prop_events(props: Propellers, R: np.ndarray, C: np.ndarray, cam: Camera, rayx: np.ndarray,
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
        hit = disc_pixels(cam, rayx, rayy, c, R[:, 0], R[:, 1], R[:, 2], props.radius_m, props.hub_m)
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
        # per pixel first, then repeated per crossing (elementwise: the same values as per crossing)
        hit = cnt > 0
        if share is None:
            Ip = bg[pix[hit]] + p.dark_cd
            Dp = -np.log1p(-cov[hit] * (1.0 - props.blade_contrast))
        else:
            Ip = lum[hit] + p.dark_cd
            Dp = -np.log1p(-cov[hit] * (1.0 - props.blade_contrast) * share[hit])
        ch = cnt[hit]
        cols["D"].append(np.repeat(Dp, ch))
        cols["lum"].append(np.repeat(Ip, ch))
        cols["pix"].append(np.repeat(pix[hit], ch))
        cols["entry"].append(t0_us + (first[ii] + k * period) * 1e6)
        cols["tau"].append(np.repeat(p.tau_fo_us + p.k_pr_s * 1e6 / Ip, ch))
        cols["dwell"].append(np.repeat(dwell[hit] * 1e6, ch))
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
