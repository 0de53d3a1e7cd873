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


def list_presets() -> list[tuple[str, str]]:
    return [(k, v[0]) for k, v in PRESETS.items()]


def preset_overrides(name: str) -> dict:
    """The ``SensorParams`` overrides of preset ``name``; ``SimError`` naming the presets when unknown."""
    try:
        return dict(PRESETS[name][1])
    except KeyError:
        raise SimError(f"unknown sensor preset {name!r}; presets: {', '.join(PRESETS)}") from None


def apply_preset(params: SensorParams, name: str | None) -> SensorParams:
    """``params`` with preset ``name`` applied on top (``None``: unchanged)."""
    if name is None:
        return params
    return params.with_(**preset_overrides(name))
