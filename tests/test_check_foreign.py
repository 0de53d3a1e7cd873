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


def test_summary_takes_out_only_the_copies_the_schedule_shows_foreign():
    """check_summary --foreign: of two undetected LED-ID copies on one LED, the one whose counts
    another LED sent at that time leaves the rates (its pulses and count differences), the count
    error stays."""
    import check_runs
    import check_summary
    import pytest
    from npulse.host.sim.engine import World

    name, seed, dur = "uav-60m-mode3", 5, 1.0
    scn, cb, preset, _ = check_runs.configs()[name]
    w = World(check_runs.densify(scn, cb, name, seed), seed, dur, codebook=cb, sensor_preset=preset)
    first = [c for c in w.timeline.copies if c.transmission == 0 and c.copy == 0]
    a, b = first[0], next(c for c in first if c.led != first[0].led)
    counts = lambda c: [cb.by_name[s].pulses for s in c.symbols]
    mine, theirs = counts(a) + [20], counts(b) + [23]
    nobody = [mine[0] + 50] + mine[1:]
    det = [{"led": a.led, "start_us": a.start_us, "counts": theirs, "sent": mine},
           {"led": a.led, "start_us": a.start_us, "counts": nobody, "sent": mine}]
    diff = [g - x for g, x in zip(theirs, mine)]
    lost, gained = -sum(v for v in diff if v < 0), sum(v for v in diff if v > 0)
    run = {"config": name, "seed": seed, "duration_s": dur, "dense": True, "mode": 3, "codebook": "paper-90-checked",
           "messages_sent": 4, "messages_ok": 4, "ok_messages_out": 4, "wrong_ok": 0, "phantom_ok": 0, "wall_s": 1.0,
           "timed_copies": 40, "timed_pulses": 1000, "timed_pulses_lost": lost + 7, "timed_pulses_gained": gained + 50,
           "timed_undetected_copies": 2, "timed_undetected_detail": det}
    s = check_summary.summarize([run], foreign=True)[name]
    assert s["foreign_copies"] == {"undetected": 2, "foreign": 1, "pulses": sum(mine), "lost": lost, "gained": gained}
    rates = s["per_message_without_foreign"]["rates"]["at_rate"]
    n = 1000 - sum(mine)
    assert (rates["loss"], rates["gain"]) == (pytest.approx(7 / n), pytest.approx(50 / n))
    assert "per_message_without_foreign" not in check_summary.summarize([run])[name]
