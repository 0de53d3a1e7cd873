"""Simulator speed (target: >= 0.2x real time for the UAV scenarios on one core).

Run: ``.venv/bin/python -m pytest benchmarks/bench_sim.py --benchmark-only -s``
or without pytest-benchmark: ``.venv/bin/python -m npulse.host.sim.bench [SCENARIO ...] --seconds 3``
(prints sim-seconds per wall-second, events/s; writing EVT 3.0 included).
"""

import pytest

from npulse.host.sim.bench import bench_sim

# seeds: uav-mode1 seed 7 and uav-mode3 seed 0 hover lowest (15.8 m, most propeller events)
CASES = [("uav-mode1", 7), ("uav-mode2", 1), ("uav-mode3", 0), ("uav-mode2-ascii", 1),
         ("indoor-lamps", 0), ("bench-dense", 0)]


@pytest.mark.parametrize("scenario,seed", CASES, ids=[f"{s}-{k}" for s, k in CASES])
def test_sim_speed(benchmark, scenario, seed):
    res = benchmark.pedantic(bench_sim, args=(scenario, 2.0, seed), rounds=1, iterations=1)
    print(res)
    if scenario.startswith("uav"):
        assert res["realtime_factor"] >= 0.2
