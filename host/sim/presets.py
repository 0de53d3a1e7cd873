"""Named sensor bias presets (``npulse simulate --sensor-preset NAME``), IMX636-like.

A preset is a set of ``SensorParams`` overrides that stands for one bias setting of the real sensor.
It replaces the scenario's own sensor overrides field by field (fields the preset does not name keep
the scenario's value); without ``--sensor-preset`` a scenario keeps its own biases. The truth JSON
records the preset (``sensor_preset``) and the resulting ``sensor`` parameters.

Which IMX636 bias moves which model parameter (Prophesee bias names):

- ``bias_refr`` -> ``refractory_us`` (dead time after an event);
- ``bias_fo`` / ``bias_hpf`` -> ``tau_fo_us`` (front-end low-pass, the pixel's bandwidth cap);
- ``bias_pr`` -> ``k_pr_s`` (photoreceptor time constant k / I);
- ``bias_diff_on`` / ``bias_diff_off`` -> ``theta_on`` / ``theta_off`` (contrast thresholds).

Values and where they come from (host/sim/README.md, CALIBRATION.md "Sensor presets"):

| preset | refractory | tau_fo | k_pr | theta | source |
|---|---:|---:|---:|---:|---|
| ``imx636-default`` | 10 µs | 41 µs | 2e-3 | 0.25 | fit over all 312 EVK4 rows (the simulator's defaults) |
| ``imx636-low-noise`` | 300 µs | 41 µs | 2e-3 | 0.40 | the paper's bias tuning against spurious events (UAV scenarios) |
| ``fast`` | 1 µs | 41 µs | 2e-3 | 0.25 | tau_fo and k_pr: grid fit to the EVK4 rows 500 Hz - 30 kHz |
| ``imx636-fast`` | same as ``fast`` | | | | alias |
| ``imx636-bench-100khz`` | 1 µs | 1.6 µs | 2e-3 | 0.25 | bench note "follows to ~100 kHz": NOT calibrated |
| ``random`` | 10-500 µs | 25-80 µs | 1e-3-4e-3 | 0.2-0.5 | drawn per run (``RANDOM_RANGES``, seeded by the run) |

``random`` is not one bias setting but a draw from the range real IMX636 bias settings span
(``draw_random``): the engine draws it from the run's seed (its own stream, so the scene and the
messages are the same as without it) and the truth records the drawn values (``sensor_drawn``).
"""

from __future__ import annotations

from .errors import SimError
from .sensor import SensorParams

# Fitted on the high-frequency rows (listed 500 Hz - 30 kHz) of the EVK4 reference by a grid over
# (tau_fo_us, k_pr_s) with refractory 1 µs (calibrate.fit_fast(); CALIBRATION.md "Sensor presets").
# Grid (calibrate.fit_fast, 35 rows: rotation 0 at 1.0/1.6/2.2/3.0/5.0 m x 500 Hz..30 kHz, refractory
# 1 us), RMS of log(sim/measured): tau_fo 33/41/50 us x k_pr 1.5e-3/2e-3/2.8e-3 -> best 33 us, 2.8e-3
# (0.584), 41 us, 2e-3 0.599; a coarser grid 15..60 us x 1e-3..4e-3 is worse elsewhere (0.63..1.33).
# On all 182 rows of 500 Hz - 30 kHz (`npulse calibrate --report --sensor-preset fast`) 41 us / 2e-3
# is the better one (RMS 0.745 vs 0.764), so the preset keeps it: the table pins the front end to
# ~+-25 % and does not show a faster one. Its refractory (1 us) is a bias choice the table cannot
# confirm: the reference biases fit 10 us better (RMS 0.627 on the same rows, median ratio 0.96 vs
# 1.14 with 1 us).
FAST_TAU_FO_US = 41.0
FAST_K_PR_S = 2e-3
# Bench note (issue 14): with fast biases the IMX636 follows a LED to ~100 kHz (top usable ~125 kHz).
# One pole at 100 kHz: tau = 1 / (2 pi 100 kHz) = 1.6 us. NOT calibrated (no reference rows above
# 30 kHz listed / 15 kHz blink); for what-if runs only.
BENCH_TAU_FO_US = 1.6

PRESETS: dict[str, tuple[str, dict]] = {
    "imx636-default": ("factory-like biases; the simulator's calibrated defaults (fit over all EVK4 rows)",
                       {"theta_on": 0.25, "theta_off": 0.25, "refractory_us": 10.0,
                        "tau_fo_us": 41.0, "k_pr_s": 2e-3}),
    "imx636-low-noise": ("biases tuned against spurious events (the paper's UAV tuning): higher "
                         "thresholds, long refractory", {"theta_on": 0.4, "theta_off": 0.4,
                                                         "refractory_us": 300.0}),
    "fast": ("fast biases for short pulses: bias_refr at its shortest (1 us), front end and "
             "photoreceptor fitted to the EVK4 rows 500 Hz - 30 kHz",
             {"theta_on": 0.25, "theta_off": 0.25, "refractory_us": 1.0,
              "tau_fo_us": FAST_TAU_FO_US, "k_pr_s": FAST_K_PR_S}),
}
PRESETS["imx636-fast"] = ("alias of fast", PRESETS["fast"][1])
PRESETS["imx636-bench-100khz"] = ("uncalibrated what-if: fast, with the front end at 100 kHz (bench note)",
                                  {**PRESETS["fast"][1], "tau_fo_us": BENCH_TAU_FO_US})


RANDOM = "random"
# The ``random`` preset's ranges: field -> (low, high, "lin" | "log"). Why each (host/sim/README.md,
# "Randomised sensor"): thresholds 0.2-0.5 span the IMX636 bias_diff_on/off settings from v2e's 0.2
# to beyond the paper's low-noise 0.4, drawn apart for ON and OFF (two biases); mismatch sigma
# 0.02-0.06 (v2e 0.03 default, 0.05 "noisy"); refractory 10-500 µs (bias_refr: our fitted 10 µs to
# v2e's 0.5 ms); front end 25-80 µs (bias_fo: the EVK4 fit 41 µs pins it to +-25 %, the bias moves
# it about 2x either way) and photoreceptor k 1e-3-4e-3 (bias_pr, 2x either way of the fit); leak
# 0.01-0.5 Hz (v2e 0.01 default, 0.1 noisy; IMX636 datasheet-level dark rates) and shot noise
# 0.01-0.2 Hz before the scene's shot_scale (v2e 0.001 default, 5 Hz "noisy" in the dark: an
# overcast sky is bright, so the low end). Log-uniform where the range spans a factor > 3.
RANDOM_RANGES: dict[str, tuple[float, float, str]] = {
    "theta_on": (0.2, 0.5, "lin"),
    "theta_off": (0.2, 0.5, "lin"),
    "theta_sigma": (0.02, 0.06, "lin"),
    "refractory_us": (10.0, 500.0, "log"),
    "tau_fo_us": (25.0, 80.0, "log"),
    "k_pr_s": (1e-3, 4e-3, "log"),
    "leak_rate_hz": (0.01, 0.5, "log"),
    "shot_rate_hz": (0.01, 0.2, "log"),
}


def draw_random(rng) -> dict:
    """One draw of the ``random`` preset: ``SensorParams`` overrides (a numpy Generator, fixed order)."""
    import math

    out = {}
    for k, (lo, hi, kind) in RANDOM_RANGES.items():
        u = float(rng.random())
        v = lo + (hi - lo) * u if kind == "lin" else math.exp(math.log(lo) + (math.log(hi) - math.log(lo)) * u)
        out[k] = float(round(v, 6 if k != "k_pr_s" else 9))
    return out


def list_presets() -> list[tuple[str, str]]:
    return [(k, v[0]) for k, v in PRESETS.items()] + [
        (RANDOM, "drawn per run from the ranges of real bias settings (seeded by the run, recorded in the truth)")]


def preset_names() -> list[str]:
    return list(PRESETS) + [RANDOM]


def preset_overrides(name: str, rng=None) -> dict:
    """The ``SensorParams`` overrides of preset ``name``; ``SimError`` naming the presets when unknown.
    ``random`` draws from ``rng`` (a numpy Generator); without one it only checks the name ({})."""
    if name == RANDOM:
        return draw_random(rng) if rng is not None else {}
    try:
        return dict(PRESETS[name][1])
    except KeyError:
        raise SimError(f"unknown sensor preset {name!r}; presets: {', '.join(preset_names())}") from None


def apply_preset(params: SensorParams, name: str | None, rng=None) -> SensorParams:
    """``params`` with preset ``name`` applied on top (``None``: unchanged). ``random`` needs ``rng``."""
    if name is None:
        return params
    if name == RANDOM and rng is None:
        raise SimError("the random sensor preset is drawn per run: it needs the run's generator")
    return params.with_(**preset_overrides(name, rng))
