"""benchmarks/check_runs.py's receiver taps: each run's taps wrap the receiver's own methods, so a
worker's later runs neither pass through nor feed an earlier run's taps (they once did: every run
wrapped the previous run's taps, and a long sweep's workers grew by ~0.2 GB a run)."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))


def test_a_later_runs_taps_do_not_feed_an_earlier_runs_log():
    import check_runs
    from npulse.host import evaluate
    from npulse.host.receiver import receiver as rxmod
    from npulse.host.receiver import stream_decode

    poll, emit = stream_decode.StreamDecoder.poll, rxmod.Receiver._emit
    first, second = [], []
    try:
        check_runs._install_taps(first)
        check_runs._install_taps(second)
        name, seed = "uav-60m-mode3", 3
        scn, cb, preset, _ = check_runs.configs()[name]
        evaluate.run_scenario(check_runs.densify(scn, cb, name, seed), seed, 0.4, codebook=cb, sensor_preset=preset)
    finally:
        stream_decode.StreamDecoder.poll, rxmod.Receiver._emit = poll, emit
    assert second, "the run decoded nothing: the test needs a decoded group"
    assert first == []
