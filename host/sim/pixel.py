"""The DVS pixel model, in the spirit of v2e and DVS-Voltmeter, as one numba kernel.

Per pixel, with input luminance I(t) (cd/m^2 equivalent, piecewise constant) plus a dark floor:

1. photoreceptor (log stage): ``dL/dt = (I - e^L) / k``. Its small-signal time constant is
   ``k / I``, so the bandwidth grows with intensity (slow in the dark, fast in daylight), and the
   large-signal response is asymmetric: a step up rises at rate I/k, a step down decays
   hyperbolically (``e^L ~ 1 / (1/u0 + t/k)``). Solved exactly for constant I (logistic form).
2. front-end low-pass, two first-order stages with fixed time constants ``tau_fo`` (source
   follower) and ``tau2`` (differencing amplifier; 0 disables it): ``dV/dt = (L - V) / tau_fo``,
   ``dW/dt = (V - W) / tau2`` -- the bandwidth cap that makes the response collapse above ~10 kHz.
   Integrated with the exponential-time-differencing formula for an input linear over the step.
3. change detector: an ON event when ``W - ref >= theta_on`` (per-pixel mismatch), OFF when
   ``ref - W >= theta_off``; the crossing time is interpolated inside the step. After an event the
   pixel is held in reset for ``t_refr``: the reference follows W, changes during that time are
   lost (as in the real circuit).
4. timestamp = crossing + ``lat0`` + Gaussian jitter with sigma ``sig_ref * sqrt(I_ref / I)``
   (capped at ``sig_max``, truncated at 3 sigma, never before the crossing). The jitter is drawn from
   a counter-based hash of (seed, pixel, event number), so results do not depend on how time is cut
   into slices.

Times are float64 microseconds (absolute), intensities float64.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

U64 = np.uint64
_MASK = 0xFFFFFFFFFFFFFFFF


@njit(cache=True, inline="always")
def splitmix64(x):
    x = (x + np.uint64(0x9E3779B97F4A7C15)) & np.uint64(_MASK)
    z = x
    z = ((z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)) & np.uint64(_MASK)
    z = ((z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)) & np.uint64(_MASK)
    return z ^ (z >> np.uint64(31))


@njit(cache=True, inline="always")
def hash_uniform(seed, a, b):
    """Uniform in (0, 1) from three integers (deterministic)."""
    h = splitmix64(np.uint64(seed) ^ splitmix64(np.uint64(a) * np.uint64(0x100000001B3) + np.uint64(b)))
    return ((h >> np.uint64(11)) + np.uint64(1)) * (1.0 / 9007199254740994.0)


@njit(cache=True, inline="always")
def hash_normal(seed, a, b):
    u1 = hash_uniform(seed, a, 2 * b)
    u2 = hash_uniform(seed, a, 2 * b + 1)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@njit(cache=True, nogil=True)
def pixel_kernel_plain(pix, th_on, th_off, Lst, Vst, Wst, Rst, Tready, Nev, bg, amp, piece_t, piece_m,
                       piece_lv, params, seed, out_pix, out_t, out_p):
    """The reference kernel, one pixel after the other (``pixel_kernel`` is the same, faster).

    Advance the n pixels through the pieces; write events; return the event count or -1 (full).

    pix[n] global pixel index (hash key); th_on/th_off[n]; state Lst, Vst, Rst (reference),
    Tready (end of refractory, µs), Nev (events so far, hash counter) -- all updated in place;
    bg[n] background luminance; amp[n, K, M] LED contribution of LED k at motion step m;
    piece_t[J+1] piece boundaries (µs); piece_m[J] motion step of piece j; piece_lv[J, K] LED
    levels (0..1). params = (k_s, tau_fo_us, t_refr_us, lat0_us, sig_ref_us, I_ref, sig_max_us,
    I_dark, tau2_us). On overflow the state arrays are partially updated: the caller must restore them.
    """
    k_us = params[0] * 1e6
    tau = params[1]
    t_refr = params[2]
    lat0 = params[3]
    sig_ref = params[4]
    I_ref = params[5]
    sig_max = params[6]
    I_dark = params[7]
    tau2 = params[8]
    two = tau2 > 0.0
    n = pix.shape[0]
    K = amp.shape[1]
    J = piece_m.shape[0]
    cap = out_t.shape[0]
    ne_out = 0
    for i in range(n):
        L = Lst[i]
        V = Vst[i]
        W = Wst[i]
        ref = Rst[i]
        tr = Tready[i]
        nev = Nev[i]
        ton = th_on[i]
        toff = th_off[i]
        thmin = min(ton, toff)
        pid = pix[i]
        for j in range(J):
            I = bg[i] + I_dark
            m = piece_m[j]
            for k in range(K):
                I += amp[i, k, m] * piece_lv[j, k]
            lnI = math.log(I)
            t = piece_t[j]
            tend = piece_t[j + 1]
            sig = sig_ref * math.sqrt(I_ref / I)
            if sig > sig_max:
                sig = sig_max
            while t < tend:
                dL = lnI - L
                dV = L - V
                dW = V - W
                if abs(dL) < 1e-5 and abs(dV) < 1e-5 and abs(dW) < 1e-5:
                    if t < tr:
                        ref = W
                    t = tend
                    break
                u = math.exp(L)
                rateL = abs(I - u) / k_us
                rateV = abs(dV) / tau
                if two:
                    rW = abs(dW) / tau2
                    if rW > rateV:
                        rateV = rW
                hV = 0.25 * thmin / (rateV + 1e-30)
                hL = 0.25 * thmin / (rateL + 1e-30)
                if hL < 0.125 * tau:
                    hL = 0.125 * tau
                h = min(hV, hL)
                if h < 0.02:
                    h = 0.02
                if t + h > tend:
                    h = tend - t
                if t < tr and t + h > tr:
                    h = tr - t
                # stage 1, exact for constant I
                a = I * h / k_us
                r = I / u - 1.0
                L1 = lnI - math.log1p(r * math.exp(-a)) if a < 700 else lnI
                # stage 2, ETD with L linear over the step
                s = (L1 - L) / h
                e = math.exp(-h / tau)
                V1 = L1 - s * tau + (V - L + s * tau) * e
                if two:
                    s2 = (V1 - V) / h
                    e2 = math.exp(-h / tau2)
                    W1 = V1 - s2 * tau2 + (W - V + s2 * tau2) * e2
                else:
                    W1 = V1
                t1 = t + h
                if t < tr:
                    # in reset for the whole step (h was cut at tr)
                    ref = W1
                else:
                    # crossings inside [t, t1]; W assumed linear inside the step
                    ta = t
                    Va = W
                    while True:
                        if W1 - ref >= ton:
                            pol = 1
                            lvl = ref + ton
                        elif ref - W1 >= toff:
                            pol = 0
                            lvl = ref - toff
                        else:
                            break
                        dv = W1 - Va
                        frac = (lvl - Va) / dv if dv != 0.0 else 1.0
                        if frac < 0.0:
                            frac = 0.0
                        elif frac > 1.0:
                            frac = 1.0
                        tc = ta + frac * (t1 - ta)
                        z = hash_normal(seed, pid, nev)
                        if z > 3.0:
                            z = 3.0
                        elif z < -3.0:
                            z = -3.0
                        d = lat0 + sig * z
                        if d < 0.0:
                            d = 0.0
                        if ne_out >= cap:
                            return -1
                        out_pix[ne_out] = pid
                        out_t[ne_out] = tc + d
                        out_p[ne_out] = pol
                        ne_out += 1
                        nev += 1
                        ref = lvl
                        tr = tc + t_refr
                        if tr >= t1:
                            ref = W1
                            break
                        # resume at the end of the refractory time
                        Va = Va + (W1 - Va) * ((tr - ta) / (t1 - ta))
                        ta = tr
                        ref = Va
                L = L1
                V = V1
                W = W1
                t = t1
        Lst[i] = L
        Vst[i] = V
        Wst[i] = W
        Rst[i] = ref
        Tready[i] = tr
        Nev[i] = nev
    return ne_out


LANES = 2  # pixels advanced side by side by ``pixel_kernel`` (measured: 2 pays, 4 does not)
_QUARTER_ULP = 2.0 ** -56  # |y| * 2^-56 < ulp(y) / 4 for every finite y != 0


@njit(cache=True, nogil=True, error_model="numpy")
def pixel_kernel(pix, th_on, th_off, Lst, Vst, Wst, Rst, Tready, Nev, bg, amp, piece_t, piece_m, piece_lv,
                 params, seed, out_pix, out_t, out_p):
    """``pixel_kernel_plain``, faster, with the same result bit for bit (same arguments, same return).

    Every pixel goes through exactly the floating-point operations of the plain kernel, in the same
    order; what changes is only what runs beside what, and which repeated values are reused:

    - ``LANES`` pixels are advanced side by side, one step each per round, in phases (exp of the
      state, step length, exponentials, log1p, the rest), so that the CPU overlaps the long
      dependency chains of independent pixels. Events are written as they come and put back into
      the plain kernel's order (pixel by pixel) at the end by a stable counting sort;
    - while the photoreceptor sits exactly on its target (``L == ln I``, the V stage still lagging),
      ``exp(L)`` and ``I / exp(L) - 1`` are those of the piece (computed once), and when
      ``|r| / (1 + a)`` bounds ``|log1p(r e^-a)|`` below a quarter ulp of ``ln I`` the plain kernel's
      ``L1 = ln I - log1p(r e^-a)`` rounds to ``ln I``: it is taken without the two calls;
    - division by zero, which the plain kernel raises (numba's Python error model), is checked
      explicitly where it can happen (parameters, a piece's luminance, exp(L) underflowing).
    """
    k_us = params[0] * 1e6
    tau = params[1]
    t_refr = params[2]
    lat0 = params[3]
    sig_ref = params[4]
    I_ref = params[5]
    sig_max = params[6]
    I_dark = params[7]
    tau2 = params[8]
    two = tau2 > 0.0
    if k_us == 0.0 or tau == 0.0:
        raise ZeroDivisionError("float division by zero (k_pr_s or tau_fo_us is 0)")
    n = pix.shape[0]
    K = amp.shape[1]
    J = piece_m.shape[0]
    cap = out_t.shape[0]
    G = LANES
    ne_out = 0
    out_i = np.empty(cap, np.int64)  # the pixel (row of idx) of every event written
    # per lane: pixel, piece, pixel state and the piece's values
    li = np.full(G, -1, np.int64)
    lj = np.zeros(G, np.int64)
    lnev = np.zeros(G, np.int64)
    lpid = np.zeros(G, np.int64)
    live = np.zeros(G, np.bool_)
    step = np.zeros(G, np.bool_)
    lL = np.zeros(G)
    lV = np.zeros(G)
    lW = np.zeros(G)
    lref = np.zeros(G)
    ltr = np.zeros(G)
    lt = np.zeros(G)
    ltend = np.zeros(G)
    lI = np.zeros(G)
    llnI = np.zeros(G)
    lsig = np.zeros(G)
    lton = np.zeros(G)
    ltoff = np.zeros(G)
    lthmin = np.zeros(G)
    # per lane: the values of the step in progress
    lu = np.zeros(G)
    lh = np.zeros(G)
    la = np.zeros(G)
    lL1 = np.zeros(G)
    le = np.zeros(G)
    # per lane: exp(ln I) and I / exp(ln I) - 1 of the piece (once known), L == ln I this step, skip
    leu = np.zeros(G)
    ler = np.zeros(G)
    leqh = np.zeros(G, np.bool_)
    leq = np.zeros(G, np.bool_)
    lskip = np.zeros(G, np.bool_)
    nxt = 0
    for g in range(G):
        live[g] = True
        lj[g] = J  # no piece left: the lane takes a pixel first
    nlive = G
    while nlive > 0:
        # phase 0: every lane to a step that has to be computed (pieces, pixels, settled pieces)
        for g in range(G):
            step[g] = False
            if not live[g]:
                continue
            while True:
                t = lt[g]
                tend = ltend[g]
                if t < tend:
                    L = lL[g]
                    V = lV[g]
                    W = lW[g]
                    dL = llnI[g] - L
                    dV = L - V
                    dW = V - W
                    if abs(dL) < 1e-5 and abs(dV) < 1e-5 and abs(dW) < 1e-5:
                        if t < ltr[g]:
                            lref[g] = W
                        lt[g] = tend
                        continue
                    step[g] = True
                    break
                j = lj[g] + 1
                if j >= J:
                    i = li[g]
                    if i >= 0:
                        Lst[i] = lL[g]
                        Vst[i] = lV[g]
                        Wst[i] = lW[g]
                        Rst[i] = lref[g]
                        Tready[i] = ltr[g]
                        Nev[i] = lnev[g]
                    if nxt >= n:
                        live[g] = False
                        nlive -= 1
                        break
                    i = nxt
                    nxt += 1
                    li[g] = i
                    lL[g] = Lst[i]
                    lV[g] = Vst[i]
                    lW[g] = Wst[i]
                    lref[g] = Rst[i]
                    ltr[g] = Tready[i]
                    lnev[g] = Nev[i]
                    lton[g] = th_on[i]
                    ltoff[g] = th_off[i]
                    lthmin[g] = min(th_on[i], th_off[i])
                    lpid[g] = pix[i]
                    j = 0
                    if J == 0:
                        lj[g] = J
                        continue
                lj[g] = j
                i = li[g]
                I = bg[i] + I_dark
                m = piece_m[j]
                for k in range(K):
                    I += amp[i, k, m] * piece_lv[j, k]
                if I == 0.0:
                    raise ZeroDivisionError("float division by zero (a pixel's luminance is 0)")
                lI[g] = I
                llnI[g] = math.log(I)
                lt[g] = piece_t[j]
                ltend[g] = piece_t[j + 1]
                sig = sig_ref * math.sqrt(I_ref / I)
                if sig > sig_max:
                    sig = sig_max
                lsig[g] = sig
                leqh[g] = False
        # phase 1: u = exp(L)
        for g in range(G):
            if step[g]:
                if lL[g] == llnI[g]:
                    if not leqh[g]:
                        leu[g] = math.exp(llnI[g])
                        if leu[g] == 0.0:
                            raise ZeroDivisionError("float division by zero (exp(L) underflows)")
                        ler[g] = lI[g] / leu[g] - 1.0
                        leqh[g] = True
                    lu[g] = leu[g]
                    leq[g] = True
                else:
                    lu[g] = math.exp(lL[g])
                    if lu[g] == 0.0:
                        raise ZeroDivisionError("float division by zero (exp(L) underflows)")
                    leq[g] = False
        # phase 2: the step length
        for g in range(G):
            if step[g]:
                L = lL[g]
                V = lV[g]
                W = lW[g]
                I = lI[g]
                u = lu[g]
                t = lt[g]
                tend = ltend[g]
                tr = ltr[g]
                thmin = lthmin[g]
                dV = L - V
                dW = V - W
                rateL = abs(I - u) / k_us
                rateV = abs(dV) / tau
                if two:
                    rW = abs(dW) / tau2
                    if rW > rateV:
                        rateV = rW
                hV = 0.25 * thmin / (rateV + 1e-30)
                hL = 0.25 * thmin / (rateL + 1e-30)
                if hL < 0.125 * tau:
                    hL = 0.125 * tau
                h = min(hV, hL)
                if h < 0.02:
                    h = 0.02
                if t + h > tend:
                    h = tend - t
                if t < tr and t + h > tr:
                    h = tr - t
                lh[g] = h
                la[g] = I * h / k_us
        # phase 3: exponentials (stage 1's e^-a, stage 2's e^-h/tau)
        for g in range(G):
            if step[g]:
                a = la[g]
                if leq[g] and (ler[g] == 0.0 or abs(ler[g]) / (1.0 + a) < abs(llnI[g]) * _QUARTER_ULP):
                    lskip[g] = True
                else:
                    lskip[g] = False
                    if a < 700:
                        r = ler[g] if leq[g] else lI[g] / lu[g] - 1.0
                        lL1[g] = r * math.exp(-a)
                le[g] = math.exp(-lh[g] / tau)
        # phase 4: stage 1, exact for constant I
        for g in range(G):
            if step[g]:
                if lskip[g]:
                    lL1[g] = llnI[g]
                elif la[g] < 700:
                    lL1[g] = llnI[g] - math.log1p(lL1[g])
                else:
                    lL1[g] = llnI[g]
        # phase 5: stage 2 (ETD), the change detector, the events
        for g in range(G):
            if not step[g]:
                continue
            L = lL[g]
            V = lV[g]
            W = lW[g]
            h = lh[g]
            L1 = lL1[g]
            e = le[g]
            t = lt[g]
            tr = ltr[g]
            ref = lref[g]
            s = (L1 - L) / h
            V1 = L1 - s * tau + (V - L + s * tau) * e
            if two:
                s2 = (V1 - V) / h
                e2 = math.exp(-h / tau2)
                W1 = V1 - s2 * tau2 + (W - V + s2 * tau2) * e2
            else:
                W1 = V1
            t1 = t + h
            if t < tr:
                ref = W1
            else:
                ton = lton[g]
                toff = ltoff[g]
                ta = t
                Va = W
                while True:
                    if W1 - ref >= ton:
                        pol = 1
                        lvl = ref + ton
                    elif ref - W1 >= toff:
                        pol = 0
                        lvl = ref - toff
                    else:
                        break
                    dv = W1 - Va
                    frac = (lvl - Va) / dv if dv != 0.0 else 1.0
                    if frac < 0.0:
                        frac = 0.0
                    elif frac > 1.0:
                        frac = 1.0
                    tc = ta + frac * (t1 - ta)
                    nev = lnev[g]
                    z = hash_normal(seed, lpid[g], nev)
                    if z > 3.0:
                        z = 3.0
                    elif z < -3.0:
                        z = -3.0
                    d = lat0 + lsig[g] * z
                    if d < 0.0:
                        d = 0.0
                    if ne_out >= cap:
                        return -1
                    out_pix[ne_out] = lpid[g]
                    out_t[ne_out] = tc + d
                    out_p[ne_out] = pol
                    out_i[ne_out] = li[g]
                    ne_out += 1
                    lnev[g] = nev + 1
                    ref = lvl
                    tr = tc + t_refr
                    if tr >= t1:
                        ref = W1
                        break
                    Va = Va + (W1 - Va) * ((tr - ta) / (t1 - ta))
                    ta = tr
                    ref = Va
            lL[g] = L1
            lV[g] = V1
            lW[g] = W1
            lref[g] = ref
            ltr[g] = tr
            lt[g] = t1
    # the events back into the plain kernel's order: pixel by pixel (stable counting sort)
    if ne_out:
        cnt = np.zeros(n + 1, np.int64)
        for q in range(ne_out):
            cnt[out_i[q] + 1] += 1
        for q in range(n):
            cnt[q + 1] += cnt[q]
        tp = out_pix[:ne_out].copy()
        tt = out_t[:ne_out].copy()
        tpp = out_p[:ne_out].copy()
        for q in range(ne_out):
            c = cnt[out_i[q]]
            cnt[out_i[q]] += 1
            out_pix[c] = tp[q]
            out_t[c] = tt[q]
            out_p[c] = tpp[q]
    return ne_out

@njit(cache=True, nogil=True)
def relaxing(Lst, Vst, Wst, bg, I_dark, tol):
    """Mask of pixels whose state is not yet at steady state for their background."""
    n = Lst.shape[0]
    out = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        lnI = math.log(bg[i] + I_dark)
        if abs(Lst[i] - lnI) > tol or abs(Vst[i] - Lst[i]) > tol or abs(Wst[i] - Vst[i]) > tol:
            out[i] = True
    return out


@njit(cache=True, nogil=True)
def disc_select(u0, u1, v0, v1, u, v, lim, width):
    """Pixels (v * width + u, row-major) of the box u0..u1 x v0..v1 whose squared distance to the
    nearest of the points (u[m], v[m]) is <= lim; a pixel with a NaN distance to any point is not
    taken (the rule of ``np.min(d2, axis=1) <= lim``, which the simulator used before, exactly)."""
    out = np.empty((v1 - v0 + 1) * (u1 - u0 + 1), dtype=np.int64)
    n = 0
    M = u.shape[0]
    for vi in range(v0, v1 + 1):
        fv = float(vi)
        for ui in range(u0, u1 + 1):
            fu = float(ui)
            best = np.inf
            bad = False
            for m in range(M):
                dx = fu - u[m]
                dy = fv - v[m]
                d = dx * dx + dy * dy
                if d != d:
                    bad = True
                    break
                if d < best:
                    best = d
            if not bad and best <= lim:
                out[n] = vi * width + ui
                n += 1
    return out[:n]


@njit(cache=True, nogil=True)
def time_argsort(t):
    """Stable argsort of int64 timestamps by counting sort when their span is small, else merge."""
    n = t.shape[0]
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    lo = t[0]
    hi = t[0]
    for i in range(n):
        v = t[i]
        if v < lo:
            lo = v
        if v > hi:
            hi = v
    span = hi - lo + 1
    if span > 4 * n + (1 << 16):
        return np.argsort(t, kind="mergesort")
    cnt = np.zeros(span + 1, dtype=np.int64)
    for i in range(n):
        cnt[t[i] - lo + 1] += 1
    for k in range(1, span + 1):
        cnt[k] += cnt[k - 1]
    out = np.empty(n, dtype=np.int64)
    for i in range(n):
        k = t[i] - lo
        out[cnt[k]] = i
        cnt[k] += 1
    return out
