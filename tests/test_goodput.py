"""Issue 14 items 4 and 4b: ``npulse figures goodput`` (host/goodput.py) and ``npulse bench --codebook``."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

from npulse.host import goodput as G

ROOT = Path(__file__).resolve().parents[1]


def npulse(*argv):
    r = subprocess.run([sys.executable, "-m", "npulse", *map(str, argv)], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    return r


def _run(seed, sent, ok, wrong=0, air=(30_000,), lat=(25_000.0,)):
    return {"seed": seed, "messages_sent": sent, "messages_ok": ok, "wrong_ok": wrong, "phantom_ok": 0,
            "airtimes_us": list(air), "latencies_us": list(lat)}


def test_goodput_counts_float5_bits_over_the_airtime():
    p = G.Point("uav", 2, 20.0, 100, "paper-90-tp100us")
    row = G.summarize(p, [_run(1, 10, 10), _run(2, 10, 10, air=(34_000,))])
    assert math.isclose(G.BITS_PER_VALUE, math.log2(1e5))
    assert row["MAR"] == 100.0 and row["meets"] and row["seeds"] == "1 2"
    assert math.isclose(row["goodput_bps"], 3 * G.BITS_PER_VALUE / 0.032, rel_tol=1e-3)  # 3 values per 32 ms
    assert row["latency_ms_median"] == 25.0
    # one lie, or one message lost in 1000, and the point does not meet the target
    assert not G.summarize(p, [_run(1, 10, 10, wrong=1)])["meets"]
    assert not G.summarize(p, [_run(1, 1000, 998)])["meets"]


def test_schedule_follows_the_link():
    from npulse.protocol.generated import Paper90Codec

    scn, dur = G.scenario_for(G.Point("uav", 1, 40.0, 2000, "paper-90"), Paper90Codec.codebook().link, 2)
    assert scn.online_period_s == 3.0 and scn.altitude_m == (40.0, 40.0) and math.isclose(dur, 6.2)
    lab, _ = G.scenario_for(G.Point("lab", 2, 10.0, 2000, "paper-90"), Paper90Codec.codebook().link, 1)
    assert lab.distance_m == 10.0 and lab.mode == 2 and lab.rig == "panel"


def test_figures_goodput_small_run(tmp_path):
    """A small setting (one seed, one reading, one point) through the CLI: the figure and its CSV."""
    png, out = tmp_path / "g.png", tmp_path / "g.csv"
    npulse("figures", "goodput", "-o", png, "--csv", out, "--seeds", "1", "--readings", "1", "--periods-us", "100",
           "--modes", "1", "--lab-distances", "2", "--uav-distances", "")
    rows = list(csv.DictReader(out.open()))
    assert png.stat().st_size > 0 and len(rows) == 1
    r = rows[0]
    assert (r["rig"], r["t_p_us"], r["codebook"], r["seeds"]) == ("lab", "100", "paper-90-tp100us", "1000")
    assert int(r["messages_sent"]) >= 1 and float(r["bits_per_value"]) == round(G.BITS_PER_VALUE, 3)


def test_bench_takes_a_fast_codebook():
    r = npulse("bench", "--codebook", "paper-90-tp100us", "--scenario", "indoor-dark", "--duration", "0.05",
               "--evt3-events", "20000", "--sensor-preset", "fast", "--json")
    d = json.loads(r.stdout)
    assert d["codebook"] == "paper-90-tp100us" and d["t_p_us"] == 100 and d["sensor_preset"] == "fast"
    assert d["events"] > 0 and d["latency_bound_us"] == 1500 + 100  # G + t_p of the fast link
