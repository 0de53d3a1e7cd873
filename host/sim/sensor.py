"""The simulated IMX636 sensor: parameters, per-pixel mismatch and state, noise processes.

The pixel dynamics are in ``pixel.py``. This module holds the full-array per-pixel state (so that
pixels can enter and leave the simulated set from one time slice to the next), the threshold
mismatch, hot pixels and the background-activity noise, which is drawn as Poisson point processes
over the array (leak: ON events at a per-pixel rate with log-normal spread; shot noise: ON/OFF
with equal probability; hot pixels: a few pixels firing at hundreds of Hz).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np

from .pixel import pixel_kernel, relaxing

# Global constants fitted to the EVK4 reference measurement (see calibrate.py, CALIBRATION.md).
# They are used by every scenario; calibrate.fit() re-derives them.
FITTED = {
    "tau_fo_us": 41.0,
    "tau2_us": 0.0,
}


@dataclass(frozen=True)
class SensorParams:
    """IMX636-like pixel parameters (times in µs, luminance in cd/m^2 equivalent)."""

    theta_on: float = 0.25  # log-intensity contrast threshold
    theta_off: float = 0.25
    theta_sigma: float = 0.04  # per-pixel mismatch (absolute, Gaussian)
    k_pr_s: float = 2e-3  # photoreceptor: time constant k / I (s at 1 cd/m^2)
    tau_fo_us: float = FITTED["tau_fo_us"]  # fixed front-end low-pass (bandwidth cap) ...
    tau2_us: float = FITTED["tau2_us"]  # ... and its second stage (0: none)
    refractory_us: float = 10.0
    latency_us: float = 30.0  # fixed readout latency
    jitter_us: float = 10.0  # timestamp jitter sigma at jitter_ref_cd ...
    jitter_ref_cd: float = 100.0  # ... scaling as sqrt(jitter_ref_cd / I)
    jitter_max_us: float = 300.0
    dark_cd: float = 1e-3  # dark current, as luminance
    shot_rate_hz: float = 0.05  # per pixel, ON/OFF
    leak_rate_hz: float = 0.05  # per pixel (median), ON
    leak_sigma: float = 0.5  # log-normal spread of the per-pixel leak rate
    hot_fraction: float = 1e-4
    hot_rate_hz: float = 200.0  # median hot-pixel rate

    def with_(self, **kw) -> "SensorParams":
        return replace(self, **kw)

    def kernel_params(self) -> np.ndarray:
        return np.array([self.k_pr_s, self.tau_fo_us, self.refractory_us, self.latency_us,
                         self.jitter_us, self.jitter_ref_cd, self.jitter_max_us, self.dark_cd,
                         self.tau2_us])

    @property
    def max_delay_us(self) -> float:
        return self.latency_us + 3.0 * self.jitter_max_us

    def to_dict(self) -> dict:
        return asdict(self)


class Sensor:
    """Full-array state of one simulated sensor (width x height pixels)."""

    def __init__(self, params: SensorParams, width: int, height: int, rng: np.random.Generator,
                 hash_seed: int):
        self.p = params
        self.width = width
        self.height = height
        n = width * height
        self.n = n
        self.hash_seed = int(hash_seed) & 0x7FFFFFFFFFFFFFFF
        lo = 0.3 * min(params.theta_on, params.theta_off)
        self.th_on = np.maximum(rng.normal(params.theta_on, params.theta_sigma, n), lo)
        self.th_off = np.maximum(rng.normal(params.theta_off, params.theta_sigma, n), lo)
        self.L = np.zeros(n)
        self.V = np.zeros(n)
        self.W = np.zeros(n)
        self.ref = np.zeros(n)
        self.tready = np.full(n, -1e18)
        self.nev = np.zeros(n, dtype=np.int64)
        self.live = np.zeros(n, dtype=bool)
        leak = params.leak_rate_hz * np.exp(params.leak_sigma * rng.standard_normal(n))
        self.leak_total = float(leak.sum())
        self.leak_cdf = np.cumsum(leak)
        n_hot = int(round(params.hot_fraction * n))
        self.hot_pix = np.sort(rng.choice(n, n_hot, replace=False)) if n_hot else np.zeros(0, np.int64)
        self.hot_rate = params.hot_rate_hz * np.exp(0.7 * rng.standard_normal(n_hot))
        self._cap = 1 << 16

    # -- the LED engine ----------------------------------------------------------------------

    def activate(self, idx: np.ndarray, bg: np.ndarray) -> None:
        """Initialise pixels used for the first time at steady state for their background
        (``idx`` sorted, ``bg`` the background of those pixels)."""
        new = idx[~self.live[idx]]
        if not new.size:
            return
        b = bg[np.searchsorted(idx, new)]
        lnI = np.log(b + self.p.dark_cd)
        self.L[new] = lnI
        self.V[new] = lnI
        self.W[new] = lnI
        # the reference sits anywhere inside the dead band
        u = _hash_uniform_vec(self.hash_seed ^ 0x5EED, new)
        self.ref[new] = lnI + (u - 0.5) * 0.9 * np.minimum(self.th_on[new], self.th_off[new])
        self.live[new] = True

    def run(self, idx: np.ndarray, bg: np.ndarray, amp: np.ndarray, piece_t: np.ndarray,
            piece_m: np.ndarray, piece_lv: np.ndarray):
        """Advance pixels ``idx`` (sorted, unique) through the pieces. Returns (pix, t, p)."""
        self.activate(idx, bg)
        L = self.L[idx]
        V = self.V[idx]
        Wv = self.W[idx]
        R = self.ref[idx]
        T = self.tready[idx]
        N = self.nev[idx]
        th_on = self.th_on[idx]
        th_off = self.th_off[idx]
        kp = self.p.kernel_params()
        while True:
            Lc, Vc, Wc, Rc, Tc, Nc = L.copy(), V.copy(), Wv.copy(), R.copy(), T.copy(), N.copy()
            op = np.empty(self._cap, np.int64)
            ot = np.empty(self._cap, np.float64)
            opp = np.empty(self._cap, np.int8)
            m = pixel_kernel(idx, th_on, th_off, Lc, Vc, Wc, Rc, Tc, Nc, bg, amp, piece_t, piece_m, piece_lv,
                             kp, self.hash_seed, op, ot, opp)
            if m >= 0:
                break
            self._cap *= 4
        self.L[idx] = Lc
        self.V[idx] = Vc
        self.W[idx] = Wc
        self.ref[idx] = Rc
        self.tready[idx] = Tc
        self.nev[idx] = Nc
        return op[:m].copy(), ot[:m].copy(), opp[:m].copy()

    def still_relaxing(self, idx: np.ndarray, bg: np.ndarray, tol: float = 1e-3) -> np.ndarray:
        """The subset of ``idx`` whose state has not settled on its background yet."""
        if not idx.size:
            return idx
        return idx[relaxing(self.L[idx], self.V[idx], self.W[idx], bg, self.p.dark_cd, tol)]

    # -- noise -------------------------------------------------------------------------------

    def noise(self, t0_us: float, t1_us: float, rng: np.random.Generator, shot_scale: float = 1.0):
        """Background activity in [t0, t1): (pix, t_us, p)."""
        dt = (t1_us - t0_us) * 1e-6
        parts = []
        n_leak = rng.poisson(self.leak_total * dt)
        if n_leak:
            pix = np.searchsorted(self.leak_cdf, rng.random(n_leak) * self.leak_total, side="right")
            parts.append((np.minimum(pix, self.n - 1), np.ones(n_leak, np.int8)))
        n_shot = rng.poisson(self.p.shot_rate_hz * shot_scale * self.n * dt)
        if n_shot:
            parts.append((rng.integers(0, self.n, n_shot), rng.integers(0, 2, n_shot).astype(np.int8)))
        if self.hot_pix.size:
            k = rng.poisson(self.hot_rate * dt)
            tot = int(k.sum())
            if tot:
                parts.append((np.repeat(self.hot_pix, k), rng.integers(0, 2, tot).astype(np.int8)))
        if not parts:
            return np.zeros(0, np.int64), np.zeros(0), np.zeros(0, np.int8)
        pix = np.concatenate([a for a, _ in parts]).astype(np.int64)
        pol = np.concatenate([b for _, b in parts])
        t = t0_us + rng.random(pix.size) * (t1_us - t0_us)
        return pix, t, pol


def _hash_uniform_vec(seed: int, idx: np.ndarray) -> np.ndarray:
    """Vectorised splitmix64-based uniforms for per-pixel constants (same spirit as pixel.py)."""
    m = np.uint64(0xFFFFFFFFFFFFFFFF)
    with np.errstate(over="ignore"):
        x = (idx.astype(np.uint64) * np.uint64(0x9E3779B97F4A7C15) + np.uint64(seed)) & m
        x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        x = x ^ (x >> np.uint64(31))
    return ((x >> np.uint64(11)).astype(np.float64) + 1.0) / 9007199254740994.0


def seed_material(name: str, seed: int) -> list[int]:
    """Integers for np.random.SeedSequence from (scenario name, seed)."""
    import zlib

    return [zlib.crc32(name.encode("utf-8")), int(seed) & 0xFFFFFFFF, int(seed) >> 32 & 0xFFFFFFFF]
