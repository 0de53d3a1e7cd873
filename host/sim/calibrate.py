"""Calibration of the sensor model against a real EVK4 measurement (``npulse calibrate --report``).

Reference: ``shared/data/reference/evk4_events_per_blink_period.csv`` -- a Prophesee EVK4 (IMX636,
1280x720) with a 2.5 mm F1.6 fisheye and a UV filter, watching one arm of an MRS UVDAR UAV (UV
LEDs, Lambertian) blinking as a square wave; mean events per blink period inside an ROI around the
arm at 13 distances x 12 frequencies, UAV rotated 0 and 45 degrees. Facts from the source thesis
(kubakubakuba/mrs-uvdar-distance-estimator, docs/src/*.tex, lib.py) that the model uses:

- the listed frequency f is what was sent to the UVDAR unit; the LED square wave has half that
  frequency (period 2/f, each half 1/f);
- per period the thesis counts the events between consecutive peaks of the ON-event histogram
  (bins of max(1/(10 f), 20 µs), ``scipy.signal.find_peaks`` with a minimum distance of 1/f);
  the simulated value is counted the same way (``thesis_count``) and directly per true period;
- rotation 0: one LED faces the camera; rotation 45: two LEDs (4 cm apart) seen at 45 degrees
  (Lambertian factor cos 45 each).

The simulated setup uses the simulator's own pixel model (``pixel.py``), PSF and photometry
(``optics.py``) and noise (``sensor.py``) with the default sensor parameters. Three global constants
were fitted (Nelder-Mead on the RMS log ratio over 71 rows with >= 8 measured events: rotation
0 at 1.0, 1.6, 2.2, 3.0, 5.0 m and rotation 45 at 1.4, 4.0 m, all frequencies; ``fit()``):

- ``led_cd`` = 0.01163: the UV LED's intensity in the units of the UV-filtered scene, whose
  background is assumed at 0.01 cd/m^2 equivalent (only the ratio matters);
- ``halo_alpha`` = 2.338: the exponent of the lens halo (halo fraction 0.3, core radius 2 px fixed):
  the fisheye with its UV filter scatters a lot; the slow, dim far halo is what makes the counts
  keep rising towards low frequencies (pixels with a long photoreceptor time constant k/I);
- ``tau_fo_us`` = 41: the front-end low-pass (bandwidth cap), which makes the response collapse
  above ~10 kHz. This one is a sensor property and is used by every scenario.

Everything else (threshold 0.25 +- 0.04, k = 2e-3 cd s/m^2, refractory 10 µs, noise rates) is
fixed a priori. Each row is simulated after a 50 ms warm-up (the real LED blinked continuously, so
the pixels are in their periodic steady state). The report puts simulated and measured values side
by side with their ratio and, for every row off by more than 2x, the reason (``explain``).

Result with these constants: 276 of 312 rows within 2x (246 within 1.5x), 206 of the 208 rows below
5 kHz. The rest: 30 rows of the high-frequency floor (the measured counts flatten at 2-50 events per
period above 5 kHz and stop falling with distance; the model's response has collapsed), 4 rows of
the bandwidth limit at 1-1.6 m (the real collapse is steeper than one pole), 2 rows at 10 Hz and
45 degrees, 1.0-1.2 m (measured 2.5x the 0-degree count; diffraction spikes).
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import CalibrationDataError
from .optics import Camera, PSF, point_source_scale
from .sensor import FITTED, Sensor, SensorParams

REFERENCE_CSV = "evk4_events_per_blink_period.csv"

# The fitted constants (see the module docstring).
CONSTANTS = {"led_cd": 0.01163, "halo_alpha": 2.338, "tau_fo_us": FITTED["tau_fo_us"]}
FIXED = {"background_cd": 0.01, "halo_fraction": 0.3, "halo_r_px": 2.0, "core_sigma_px": 0.8,
         "lens_mm": 2.5, "f_number": 1.6, "led_spacing_m": 0.04, "roi_half_px": 120,
         "tau2_ratio": FITTED["tau2_us"] / FITTED["tau_fo_us"], "warmup_us": 50_000}


def reference_path() -> Path:
    """Where the reference CSV is: in $NPULSE_REFERENCE_DIR when set, else the copy shipped with
    npulse (``npulse.data``: tests/data/reference of a checkout, npulse/data/reference of a wheel)."""
    from npulse.data import DataFileError, data_file

    env = os.environ.get("NPULSE_REFERENCE_DIR")
    if env:
        p = Path(env) / REFERENCE_CSV
        if p.is_file():
            return p
        raise CalibrationDataError(f"NPULSE_REFERENCE_DIR={env}: no {REFERENCE_CSV} there")
    try:
        return data_file("reference", REFERENCE_CSV)
    except DataFileError:
        raise CalibrationDataError(f"cannot find {REFERENCE_CSV} (set NPULSE_REFERENCE_DIR or pass --reference CSV)") from None


@dataclass(frozen=True)
class Row:
    rotation_deg: int
    distance_m: float
    frequency_hz: float
    mean: float
    std: float


def load_reference(path=None) -> list[Row]:
    p = Path(path) if path is not None else reference_path()
    try:
        with open(p, newline="") as f:
            r = csv.reader(f)
            head = next(r, None)
            want = ["uav_rotation_deg", "distance_m", "frequency_hz", "avg_events_per_period",
                    "std_events_per_period"]
            if head is None or [h.strip() for h in head] != want:
                raise CalibrationDataError(f"{p}:1: expected header {','.join(want)}")
            rows = []
            for ln, rec in enumerate(r, start=2):
                try:
                    rows.append(Row(int(float(rec[0])), float(rec[1]), float(rec[2]), float(rec[3]),
                                    float(rec[4])))
                except (ValueError, IndexError):
                    raise CalibrationDataError(f"{p}:{ln}: expected 5 numbers, got {rec!r}") from None
    except OSError as e:
        raise CalibrationDataError(f"{p}: {e.strerror or e}") from None
    return rows


def thesis_count(t: np.ndarray, p: np.ndarray, f_listed: float) -> float:
    """Mean events between consecutive peaks of the binned ON-event signal (the thesis' method)."""
    from scipy.signal import find_peaks

    if t.size < 2:
        return float("nan")
    T = 1e6 / f_listed
    bw = int(max(T / 10, 20))
    edges = np.arange(t.min(), t.max() + bw, bw)
    if edges.size < 3:
        return float("nan")
    sig, _ = np.histogram(t, bins=edges, weights=(p > 0).astype(np.float64))
    pk, _ = find_peaks(sig, distance=int(max(T / bw, 1)))
    if pk.size < 2:
        return float("nan")
    pt = edges[:-1][pk]
    c = np.searchsorted(t, pt[1:], "left") - np.searchsorted(t, pt[:-1], "left")
    return float(np.mean(c))


def simulate_row(distance_m: float, f_listed: float, rotation_deg: int, seed: int = 0,
                 constants: dict | None = None, periods: int | None = None, sensor: SensorParams | None = None):
    """Simulate one row of the reference; returns dict(direct, thesis, pixels, periods)."""
    c = dict(CONSTANTS, **(constants or {}))
    fx = FIXED
    sp = (sensor or SensorParams()).with_(tau_fo_us=c["tau_fo_us"],
                                          tau2_us=c["tau_fo_us"] * FIXED["tau2_ratio"])
    cam = Camera(fx["lens_mm"], fx["f_number"], 0.0, 0.0)
    psf = PSF(fx["core_sigma_px"], fx["halo_fraction"], fx["halo_r_px"], c["halo_alpha"], fx["roi_half_px"])
    T = 2e6 / f_listed  # true period (µs)
    if rotation_deg == 0:
        leds = [(0.0, 1.0)]
    else:
        g = math.cos(math.radians(rotation_deg))
        sep = fx["led_spacing_m"] * cam.f_px / distance_m / 2
        leds = [(-sep, g), (sep, g)]
    R = fx["roi_half_px"]
    n_side = 2 * R + 1
    rng = np.random.default_rng([int(distance_m * 100), int(f_listed), rotation_deg, seed])
    sensor_ = Sensor(sp, n_side, n_side, rng, seed_hash(distance_m, f_listed, rotation_deg, seed))
    vv, uu = np.mgrid[0:n_side, 0:n_side]
    dxy = (uu.ravel() - R).astype(np.float64), (vv.ravel() - R).astype(np.float64)
    amp = np.zeros(n_side * n_side)
    for off, gain in leds:
        s = point_source_scale(c["led_cd"] * gain, distance_m, 1.0, cam)
        amp += s * psf.fraction(dxy[0] - off, dxy[1])
    bgv = fx["background_cd"]
    level = max(0.1 * bgv, 0.05 * sp.k_pr_s * min(sp.theta_on, sp.theta_off) / (T / 2 * 1e-6))
    idx = np.flatnonzero(amp > level)
    if periods is None:
        periods = int(np.clip(max(5000.0 / T, 6), 6, 120))
    warm = max(2, int(math.ceil(FIXED["warmup_us"] / T)))  # reach the periodic steady state
    n = periods + warm
    bounds = np.round(np.arange(2 * n + 1) * (T / 2)).astype(np.float64)
    lv = (np.arange(2 * n) % 2 == 0).astype(np.float64)[:, None]
    bg = np.full(idx.size, bgv)
    pix, t, p = sensor_.run(idx, bg, amp[idx][:, None, None], bounds, np.zeros(2 * n, np.int64), lv)
    npix, nt, npol = sensor_.noise(0.0, bounds[-1], rng)
    t = np.concatenate((t, nt))
    p = np.concatenate((p, npol))
    o = np.argsort(t, kind="stable")
    t, p = t[o], p[o]
    sel = (t >= warm * T) & (t < bounds[-1])
    return {"direct": float(sel.sum() / periods), "thesis": thesis_count(t[sel], p[sel], f_listed),
            "pixels": int(idx.size), "periods": periods}


def seed_hash(d, f, rot, seed) -> int:
    import zlib

    return zlib.crc32(f"{d:.3f}/{f:.1f}/{rot}/{seed}".encode()) | (1 << 40)


def explain(row: Row, sim: float) -> str:
    """Why a row differs by more than 2x (the model's known limits); '' when within 2x."""
    r = sim / row.mean if row.mean > 0 else float("inf")
    if 0.5 <= r <= 2.0:
        return ""
    f = row.frequency_hz
    if f >= 5000 and r < 1:
        return ("high-frequency floor: above ~5 kHz (true blink >= 2.5 kHz) the measured counts "
                "flatten at 2-50 events/period and stop falling with distance (4 m often above 3 m), "
                "i.e. background activity inside the ROI and the counting method's peak picking; the "
                "model's LED response has collapsed (front-end bandwidth limit, fitted tau_fo) and "
                "only its weaker noise floor remains")
    if f >= 10000:
        return ("bandwidth limit at short range: the real collapse above 10 kHz is steeper than one "
                "first-order front-end pole gives; the model's brightest core pixels still follow "
                "the blink (a few events/period where the sensor gives ~3)")
    if f <= 50 and r < 1:
        return ("lowest frequency at short range: the measurement has large spread (std up to 8% "
                "of the mean) and the real fisheye's diffraction spikes and reflections (visible at "
                "10 Hz in the thesis) add slow far-field pixels that the radial halo model lacks; at "
                "45 degrees the measured count is 2.5x the 0-degree one, more than two LEDs at cos 45 "
                "can give in a Lambertian model")
    return ("unknown LED power / lens halo per recording: one global LED constant for all rows; "
            "the LED angles at 45 degrees (cos 45, 4 cm spacing) are assumed")


# The high-frequency rows (listed frequency; the LED square wave is half of it) that the fast preset
# is fitted to and that ``--sensor-preset`` summarises apart.
HF_BAND_HZ = (500.0, 30000.0)


def _summary(out: list[dict]) -> dict:
    if not out:
        return {"rows": 0, "within_2x": 0, "outside_2x": 0, "within_1_5x": 0,
                "rms_log_ratio": float("nan"), "median_ratio": float("nan")}
    lr = np.log([max(o["ratio"], 1e-3) for o in out])
    within = sum(o["within_2x"] for o in out)
    return {"rows": len(out), "within_2x": within, "outside_2x": len(out) - within,
            "within_1_5x": int(sum(0.667 <= o["ratio"] <= 1.5 for o in out)),
            "rms_log_ratio": round(float(np.sqrt(np.mean(lr ** 2))), 3),
            "median_ratio": round(float(np.exp(np.median(lr))), 3)}


def calibrate_report(path=None, rows: list[Row] | None = None, seed: int = 0, quick: bool = False,
                     constants: dict | None = None, progress=None, sensor_preset: str | None = None) -> dict:
    """Simulated vs measured events per blink period for every reference row.

    ``quick``: only rotation 0 at 1, 2, 3, 5 m and rotation 45 at 2 m (60 rows), for tests.
    ``sensor_preset``: simulate with that bias preset (presets.py; its tau_fo replaces the fitted
    one); the report then also summarises the rows in ``HF_BAND_HZ`` (``summary_hf``).
    Returns {"constants", "fixed", "rows": [...], "summary"}; each row has measured mean/std,
    simulated (thesis method and direct), ratio (thesis / measured), within_2x, explanation.
    """
    from .presets import apply_preset

    all_rows = rows if rows is not None else load_reference(path)
    if quick:
        all_rows = [r for r in all_rows if (r.rotation_deg == 0 and r.distance_m in (1.0, 2.0, 3.0, 5.0))
                    or (r.rotation_deg == 45 and r.distance_m == 2.0)]
    sp = apply_preset(SensorParams(), sensor_preset)
    c = dict(CONSTANTS, **({"tau_fo_us": sp.tau_fo_us} if sensor_preset else {}), **(constants or {}))
    out = []
    for i, r in enumerate(all_rows):
        s = simulate_row(r.distance_m, r.frequency_hz, r.rotation_deg, seed, c, sensor=sp)
        sim = s["thesis"] if math.isfinite(s["thesis"]) else s["direct"]
        ratio = sim / r.mean if r.mean > 0 else float("inf")
        ok = 0.5 <= ratio <= 2.0
        out.append({"rotation_deg": r.rotation_deg, "distance_m": r.distance_m,
                    "frequency_hz": r.frequency_hz, "measured": r.mean, "measured_std": r.std,
                    "simulated": round(sim, 2), "simulated_direct": round(s["direct"], 2),
                    "ratio": round(ratio, 3), "within_2x": ok,
                    "explanation": explain(r, sim)})
        if progress is not None:
            progress(i + 1, len(all_rows))
    summary = _summary(out)
    hf = _summary([o for o in out if HF_BAND_HZ[0] <= o["frequency_hz"] <= HF_BAND_HZ[1]])
    return {"reference": str(path or "evk4_events_per_blink_period.csv"), "constants": c,
            "fixed": dict(FIXED), "sensor_preset": sensor_preset, "sensor": sp.with_(
                tau_fo_us=c["tau_fo_us"], tau2_us=c["tau_fo_us"] * FIXED["tau2_ratio"]).to_dict(),
            "rows": out, "summary": summary, "hf_band_hz": list(HF_BAND_HZ), "summary_hf": hf}


def format_text(rep: dict) -> str:
    lines = [f"{'rot':>3} {'d_m':>4} {'f_Hz':>6} {'measured':>10} {'simulated':>10} {'ratio':>6}  note"]
    for o in rep["rows"]:
        note = "" if o["within_2x"] else "!> 2x: " + o["explanation"]
        lines.append(f"{o['rotation_deg']:>3} {o['distance_m']:>4.1f} {o['frequency_hz']:>6.0f} "
                     f"{o['measured']:>10.1f} {o['simulated']:>10.1f} {o['ratio']:>6.2f}  {note}")
    s = rep["summary"]
    c = rep["constants"]
    lines.append(f"{s['within_2x']}/{s['rows']} rows within 2x ({s['within_1_5x']} within 1.5x), "
                 f"RMS log ratio {s['rms_log_ratio']}, median ratio {s['median_ratio']}")
    h = rep.get("summary_hf")
    if h:
        lo, hi = rep["hf_band_hz"]
        lines.append(f"{lo:g}-{hi:g} Hz rows: {h['within_2x']}/{h['rows']} within 2x ({h['within_1_5x']} "
                     f"within 1.5x), RMS log ratio {h['rms_log_ratio']}, median ratio {h['median_ratio']}")
    if rep.get("sensor_preset"):
        sp = rep["sensor"]
        lines.append(f"sensor preset {rep['sensor_preset']}: refractory {sp['refractory_us']:g} us, "
                     f"tau_fo {sp['tau_fo_us']:g} us, k_pr {sp['k_pr_s']:g} cd s/m^2, "
                     f"theta {sp['theta_on']:g}/{sp['theta_off']:g}")
    lines.append("fitted constants: " + ", ".join(f"{k}={v}" for k, v in c.items()))
    return "\n".join(lines)


def format_markdown(rep: dict) -> str:
    s = rep["summary"]
    c = rep["constants"]
    out = ["# Simulator calibration against the EVK4 reference", "",
           "Simulated (the thesis' own counting method applied to simulated events) vs measured "
           "events per blink period. Fitted global constants: "
           + ", ".join(f"`{k} = {v}`" for k, v in c.items()) + ". Fixed: "
           + ", ".join(f"`{k} = {v}`" for k, v in rep["fixed"].items()) + ".", "",
           f"**{s['within_2x']} of {s['rows']} rows within 2x** ({s['within_1_5x']} within 1.5x); "
           f"RMS of log(sim/measured) = {s['rms_log_ratio']}, median ratio {s['median_ratio']}.", "",
           "| rotation | distance (m) | frequency (Hz) | measured | std | simulated | ratio | why (rows off by > 2x) |",
           "|---:|---:|---:|---:|---:|---:|---:|---|"]
    for o in rep["rows"]:
        out.append(f"| {o['rotation_deg']} | {o['distance_m']:.1f} | {o['frequency_hz']:.0f} | "
                   f"{o['measured']:.1f} | {o['measured_std']:.1f} | {o['simulated']:.1f} | "
                   f"{o['ratio']:.2f} | {o['explanation']} |")
    return "\n".join(out) + "\n"


def fit(path=None, maxfev: int = 60, seed: int = 0, verbose: bool = True) -> dict:
    """Re-fit the three constants (Nelder-Mead on the RMS log ratio; slow: minutes)."""
    from scipy.optimize import minimize

    rows = [r for r in load_reference(path) if r.mean >= 8 and (
        (r.rotation_deg == 0 and r.distance_m in (1.0, 1.6, 2.2, 3.0, 5.0))
        or (r.rotation_deg == 45 and r.distance_m in (1.4, 4.0)))]
    best = {}

    def obj(x):
        c = {"led_cd": math.exp(x[0]), "halo_alpha": 2.0 + math.exp(x[1]), "tau_fo_us": math.exp(x[2])}
        lr = [math.log(max(simulate_row(r.distance_m, r.frequency_hz, r.rotation_deg, seed, c)["direct"], 0.1)
                       / r.mean) for r in rows]
        v = float(np.sqrt(np.mean(np.square(lr))))
        if not best or v < best["rms"]:
            best.update(c, rms=v)
        if verbose:
            print(f"rms {v:.4f} " + " ".join(f"{k}={val:.4g}" for k, val in c.items()), flush=True)
        return v

    x0 = np.array([math.log(CONSTANTS["led_cd"]), math.log(CONSTANTS["halo_alpha"] - 2.0),
                   math.log(CONSTANTS["tau_fo_us"])])
    minimize(obj, x0, method="Nelder-Mead", options={"maxfev": maxfev, "xatol": 0.02, "fatol": 0.002})
    return best


def fit_fast(path=None, seed: int = 0, tau_fo_grid=(33.0, 41.0, 50.0),
             k_pr_grid=(1.5e-3, 2e-3, 2.8e-3), verbose: bool = True) -> dict:
    """Grid fit of the ``fast`` preset's front end (tau_fo_us) and photoreceptor (k_pr_s) on the
    high-frequency rows (``HF_BAND_HZ``; rotation 0 at 1.0, 1.6, 2.2, 3.0, 5.0 m), refractory 1 µs,
    the other constants as fitted: the RMS log ratio (thesis count, as the report) per grid point.
    Returns {"grid": [(tau_fo_us, k_pr_s, rms)], "best": (tau_fo_us, k_pr_s, rms)}."""
    rows = [r for r in load_reference(path) if r.rotation_deg == 0 and r.distance_m in (1.0, 1.6, 2.2, 3.0, 5.0)
            and HF_BAND_HZ[0] <= r.frequency_hz <= HF_BAND_HZ[1]]
    grid = []
    for tau in tau_fo_grid:
        for k in k_pr_grid:
            sp = SensorParams().with_(refractory_us=1.0, k_pr_s=k, tau_fo_us=tau)
            lr = []
            for r in rows:
                s = simulate_row(r.distance_m, r.frequency_hz, r.rotation_deg, seed, {"tau_fo_us": tau}, sensor=sp)
                sim = s["thesis"] if math.isfinite(s["thesis"]) else s["direct"]
                lr.append(math.log(max(sim, 1e-3) / r.mean))
            rms = float(np.sqrt(np.mean(np.square(lr))))
            grid.append((tau, k, round(rms, 4)))
            if verbose:
                print(f"tau_fo {tau:g} us  k_pr {k:g}  rms {rms:.4f}", flush=True)
    return {"rows": len(rows), "grid": grid, "best": min(grid, key=lambda g: g[2])}
