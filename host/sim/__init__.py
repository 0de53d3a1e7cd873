"""Event-camera simulator of the npulse LED link (issue 4, "Simulator").

Public API::

    simulate(scenario, seed=0, duration_s=None, edges=None) -> SimResult(events, truth)
    iter_simulate(scenario, seed=0, duration_s=None, edges=None) -> iterator of event chunks
    write_simulation(scenario, seed, duration_s, out_raw, edges=None) -> truth dict
    list_scenarios() -> [(name, description)]; SCENARIOS; get_scenario(name)
    calibrate_report(...) -> dict (see calibrate.py)

See engine.py for the structure, pixel.py for the sensor model, CALIBRATION in calibrate.py.
"""

from .engine import SimResult, World, iter_simulate, simulate, truth_path, write_simulation
from .errors import CalibrationDataError, SimError, UnknownScenarioError
from .scenarios import SCENARIOS, Scenario, get_scenario, list_scenarios

__all__ = [
    "SimResult", "World", "iter_simulate", "simulate", "write_simulation", "truth_path",
    "SimError", "UnknownScenarioError", "CalibrationDataError", "SCENARIOS", "Scenario",
    "get_scenario", "list_scenarios", "calibrate_report",
]


def calibrate_report(*args, **kwargs):
    """Simulated vs measured EVK4 events per blink period (see calibrate.calibrate_report)."""
    from .calibrate import calibrate_report as _cr

    return _cr(*args, **kwargs)
