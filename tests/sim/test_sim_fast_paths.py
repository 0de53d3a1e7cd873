"""The simulator's faster code paths give the same bits as the plain ones (issue 13's dense sweep).

- ``pixel_kernel`` (pixels side by side, exp(ln I) reused) against ``pixel_kernel_plain`` on random
  inputs (hypothesis) and inside real simulations (the kernel patched);
- the footprint (``disc_select``, the PSF only within the radius) and the blade discs
  (``disc_candidates``, per-pixel values repeated per crossing) against main's code at 61a976f
  (``_sim_reference.py``), patched into the simulator: events and truth bit-identical.
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from npulse.host.sim import engine, pixel, sensor
from npulse.host.sim import props as props_mod

sys.path.insert(0, str(Path(__file__).parent))
import _sim_reference as ref  # noqa: E402


@st.composite
def kernel_inputs(draw):
    n = draw(st.integers(0, 5))
    K = draw(st.integers(1, 3))
    M = draw(st.integers(1, 3))
    J = draw(st.integers(0, 12))
    seed = draw(st.integers(0, 2**62))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    gaps = rng.choice([1.0, 7.5, 40.0, 250.0, 1000.0], size=J) * rng.uniform(0.5, 1.5, J)
    piece_t = np.concatenate(([1000.0], 1000.0 + np.cumsum(gaps)))
    piece_m = rng.integers(0, M, J).astype(np.int64)
    piece_lv = rng.integers(0, 2, (J, K)).astype(np.float64)
    bg = 10.0 ** rng.uniform(-3, 3, n)
    amp = np.where(rng.random((n, K, M)) < 0.7, 10.0 ** rng.uniform(-2, 6, (n, K, M)), 0.0)
    dark = 1e-3
    lnb = np.log(bg + dark)
    # start settled, near it, or far from it (a pixel that was lit)
    far = rng.uniform(-4, 4, n) * (rng.random(n) < 0.5)
    L = lnb + far
    V = np.where(rng.random(n) < 0.3, L, L + rng.normal(0, 0.3, n))
    W = np.where(rng.random(n) < 0.5, V, V + rng.normal(0, 0.1, n))
    th_on = rng.uniform(0.08, 0.45, n)
    th_off = rng.uniform(0.08, 0.45, n)
    R = W + rng.uniform(-0.4, 0.4, n) * np.minimum(th_on, th_off)
    T = np.where(rng.random(n) < 0.3, 1000.0 + rng.uniform(0, 50, n), -1e18)
    N = rng.integers(0, 50, n).astype(np.int64)
    tau2 = draw(st.sampled_from([0.0, 0.0, 3.0, 20.0]))
    params = np.array([rng.uniform(1e-3, 4e-3), draw(st.sampled_from([1.6, 41.0, 60.0])),
                       draw(st.sampled_from([1.0, 10.0, 300.0])), 30.0, 10.0, 100.0, 300.0, dark, tau2])
    pix = np.sort(rng.choice(1 << 20, n, replace=False)).astype(np.int64)
    cap = draw(st.sampled_from([0, 3, 40, 100_000]))
    return (pix, th_on, th_off, L, V, W, R, T, N, bg, amp, piece_t, piece_m, piece_lv, params, seed), cap


def _run(kernel, args, cap):
    a = list(args)
    state = [x.copy() for x in a[3:9]]
    out = (np.empty(cap, np.int64), np.empty(cap), np.empty(cap, np.int8))
    m = kernel(*a[:3], *state, *a[9:], *out)
    return m, state, out


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(kernel_inputs())
def test_pixel_kernel_equals_plain(inputs):
    args, cap = inputs
    m0, s0, o0 = _run(pixel.pixel_kernel_plain, args, cap)
    m1, s1, o1 = _run(pixel.pixel_kernel, args, cap)
    assert m1 == m0
    if m0 < 0:  # out full: the caller restores the state and retries (partial state is not used)
        return
    for a, b in zip(s0, s1):
        assert a.tobytes() == b.tobytes()
    for a, b in zip(o0, o1):
        assert a[:m0].tobytes() == b[:m0].tobytes()


def test_kernel_zero_division_still_raises():
    """The plain kernel raises on a 0 divisor (numba's Python error model); the fast one checks."""
    args, _ = _fixed_args()
    a = list(args)
    a[14] = a[14].copy()
    a[14][1] = 0.0  # tau_fo_us = 0
    for k in (pixel.pixel_kernel_plain, pixel.pixel_kernel):
        with pytest.raises(ZeroDivisionError):
            _run(k, a, 100)


def _fixed_args():
    n, K, M, J = 2, 1, 1, 3
    piece_t = np.array([0.0, 100.0, 200.0, 300.0])
    lv = np.array([[1.0], [0.0], [1.0]])
    bg = np.array([1.0, 2.0])
    amp = np.full((n, K, M), 50.0)
    L = np.log(bg + 1e-3)
    params = np.array([2e-3, 41.0, 10.0, 30.0, 10.0, 100.0, 300.0, 1e-3, 0.0])
    return (np.array([5, 9]), np.full(n, 0.25), np.full(n, 0.25), L.copy(), L.copy(), L.copy(), L.copy(),
            np.full(n, -1e18), np.zeros(n, np.int64), bg, amp, piece_t, np.zeros(J, np.int64), lv, params, 7), 100


def test_disc_select_is_the_min_rule():
    rng = np.random.default_rng(5)
    W = 64
    for trial in range(40):
        M = int(rng.integers(1, 6))
        u = rng.uniform(-5, 70, M)
        v = rng.uniform(-5, 40, M)
        if trial % 7 == 0:
            u[rng.integers(M)] = np.nan
        lim = float((rng.integers(0, 12) + 0.5) ** 2)
        u0, u1, v0, v1 = 3, 50, 2, 30
        vv, uu = np.mgrid[v0:v1 + 1, u0:u1 + 1]
        uu = uu.ravel().astype(np.float64)
        vv = vv.ravel().astype(np.float64)
        with np.errstate(invalid="ignore"):
            d2 = np.min((uu[:, None] - u[None, :]) ** 2 + (vv[:, None] - v[None, :]) ** 2, axis=1)
            want = (vv[d2 <= lim] * W + uu[d2 <= lim]).astype(np.int64)
        got = pixel.disc_select(u0, u1, v0, v1, u, v, lim, W)
        assert np.array_equal(got, want)


def _hash_run(scenario, seed, seconds, **kw):
    w = engine.World(scenario, seed, seconds, **kw)
    ev = [e for e in w.iter_events()]
    ev = np.concatenate(ev) if ev else np.zeros(0)
    h = hashlib.sha256()
    for f in ("x", "y", "t", "p"):
        h.update(np.ascontiguousarray(ev[f]).tobytes())
    return ev.size, h.hexdigest(), hashlib.sha256(json.dumps(w.truth(), sort_keys=True).encode()).hexdigest()


@pytest.mark.parametrize("scenario,seconds,kw", [
    ("indoor-dark", 0.12, {"sensor_preset": "fast"}),  # the dark lab: LED events, static rig
    ("uav-mode1", 0.08, {}),  # moving rig (motion steps), blades
    ("uav-two-drones", 0.08, {}),  # eight LEDs, two bodies
])
def test_simulation_equals_plain_paths(monkeypatch, scenario, seconds, kw):
    fast = _hash_run(scenario, 11, seconds, **kw)
    monkeypatch.setattr(sensor, "pixel_kernel", pixel.pixel_kernel_plain)
    monkeypatch.setattr(engine.World, "_footprint", ref.footprint_ref)
    monkeypatch.setattr(engine, "prop_events", ref.prop_events_ref)
    plain = _hash_run(scenario, 11, seconds, **kw)
    assert fast[0] > 0
    assert fast == plain


def test_disc_pixels_equals_reference():
    from npulse.host.sim.optics import Camera
    from npulse.host.sim.scene import R_LEVEL, rot_x, rot_y, rot_z

    cam = Camera(16.0, 1.4, -0.02, 0.0)
    v, u = np.mgrid[0:cam.height, 0:cam.width]
    rx, ry = cam.undistort(u.ravel(), v.ravel())
    rng = np.random.default_rng(3)
    for _ in range(12):
        R = R_LEVEL @ rot_z(rng.uniform(0, 2 * math.pi)) @ rot_y(rng.normal(0, 0.3)) @ rot_x(rng.normal(0, 0.3))
        c = np.array([rng.uniform(-2, 2), rng.uniform(-1, 1), rng.uniform(8, 30)])
        got = props_mod.disc_pixels(cam, rx, ry, c, R[:, 0], R[:, 1], R[:, 2], 0.25, 0.03)
        want = ref.disc_pixels_ref(cam, rx, ry, c, R[:, 0], R[:, 1], R[:, 2], 0.25, 0.03)
        assert (got is None) == (want is None)
        if got is not None:
            assert want[0].size > 0
            for a, b in zip(got, want):
                assert a.tobytes() == b.tobytes()
