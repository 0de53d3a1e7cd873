"""benchmarks/check_foreign.py: a timed copy whose counts another LED sent at that time is foreign;
one whose counts no LED sent is not."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))


def test_another_leds_copy_is_foreign_and_a_count_error_is_not():
    import check_foreign
    import check_runs
    from npulse.host.sim.engine import World

    name, seed, dur = "uav-60m-mode2", 5, 1.0
    scn, cb, preset, _ = check_runs.configs()[name]
    w = World(check_runs.densify(scn, cb, name, seed), seed, dur, codebook=cb, sensor_preset=preset)
    first = [c for c in w.timeline.copies if c.transmission == 0 and c.copy == 0]
    a, b = first[0], next(c for c in first if c.led != first[0].led and c.symbols != first[0].symbols)
    counts = lambda c: [cb.by_name[s].pulses for s in c.symbols]
    theirs = counts(b) + [7]
    nobody = [counts(a)[0] + 1] + counts(a)[1:] + [7]
    run = {"config": name, "seed": seed, "duration_s": dur, "dense": True, "timed_undetected_detail": [
        {"led": a.led, "start_us": a.start_us, "counts": theirs, "sent": counts(a)},
        {"led": a.led, "start_us": a.start_us, "counts": nobody, "sent": counts(a)}]}
    rows = check_foreign.foreign_copies(run)
    assert [r["foreign"] for r in rows] == [True, any(counts(c) == nobody[:-1] for c in first if c.led != a.led)]
    assert rows[0]["sent_by"][0]["led"] == b.led
