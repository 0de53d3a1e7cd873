"""Scoring (SAR / MAR as the paper defines them) and the simulate -> decode -> score loop."""

from __future__ import annotations

import json

import numpy as np

from npulse.host import evaluate as E
from npulse.host.receiver.receiver import Message
from npulse.host.receiver.score import TruthCopy, score
from npulse.protocol.messages import Content

from test_cli import npulse

POS = np.array([[100.0, 100.0], [200.0, 100.0], [100.0, 200.0], [200.0, 200.0]])


def _msg(track_pos, symbols, copies, start=1000, status="ok", kind="led"):
    return Message(400_000, start, start + 300_000, 0, (0,), None, tuple(symbols), Content("text", text="".join(symbols)),
                   status, len(copies), sum(c == tuple(symbols) for c in copies), tuple(copies),
                   tuple(start + 100_000 * i for i in range(len(copies))), track_pos, kind)


def test_sar_counts_copies_and_mar_counts_voted_messages():
    truth = [TruthCopy(0, 0, c, 1000 + 100_000 * c, 90_000 + 100_000 * c, ("A", "B")) for c in range(3)]
    got = _msg((101.0, 99.0), "AB", [("A", "B"), ("A", "X"), ("A", "B")])
    s = score(truth, {0: 2}, [got], lambda t: POS)
    assert (s.symbols_sent, s.symbols_ok) == (6, 5)
    assert (s.messages_sent, s.messages_ok) == (1, 1) and s.mar == 100.0
    far = _msg((150.0, 150.0), "AB", [("A", "B")] * 3)  # not near any LED: matches nothing
    s = score(truth, {0: 2}, [far], lambda t: POS)
    assert s.symbols_ok == 0 and s.messages_ok == 0
    spurious = _msg((200.0, 200.0), "ZZ", [("Z", "Z")] * 3)
    s = score(truth, {0: 2}, [got, spurious], lambda t: POS)
    assert s.spurious_ok == 1


def test_short_lab_scenario_is_decoded():
    r = E.run_scenario("indoor-dark", 0, 2.0)
    assert r.score.messages_sent >= 2
    assert r.score.mar == 100.0 and r.score.sar == 100.0 and r.score.spurious_ok == 0
    assert r.to_dict()["seed"] == 0


def test_eval_cli_json():
    out = npulse("eval", "outdoor-d3", "--seeds", "1", "--duration", "2", "--json").stdout
    row = json.loads(out.splitlines()[0])
    assert row["scenario"] == "outdoor-d3" and row["seeds"] == [0] and row["MAR"] == {"mean": 100.0, "std": 0.0}


def test_eval_jobs_do_not_change_results():
    def runs(jobs):
        out = npulse("eval", "outdoor-d3", "indoor-lamps", "--seeds", "2", "--duration", "1.2", "--jobs", jobs,
                     "--json").stdout
        rows = [json.loads(x) for x in out.splitlines()]
        return [(r["scenario"], [(x["seed"], x["symbols_ok"], x["messages_ok"], x["events"]) for x in r["runs"]])
                for r in rows]

    assert runs("2") == runs("1")


def test_bench_cli_runs():
    rep = json.loads(npulse("bench", "--scenario", "indoor-dark", "--duration", "0.8", "--evt3-events", "200000",
                            "--json").stdout)
    assert rep["events"] > 0 and rep["end_to_end_mev_s"] > 0 and rep["seed"] == 0
    assert rep["latency_stream_us"]["max"] <= rep["latency_bound_us"]


def test_bench_stages_shares():
    """``--stages``: every stage of the pipeline timed, the shares of the wall time sum to one."""
    rep = json.loads(npulse("bench", "--scenario", "indoor-dark", "--duration", "0.5", "--evt3-events", "100000",
                            "--stages", "--json").stdout)
    share = rep["stages_share"]
    assert set(share) == {"filter", "detect", "track", "pulses", "decode", "vote", "read", "other"}
    assert all(v >= 0 for v in share.values()) and abs(sum(share.values()) - 1.0) < 1e-6


def test_eval_rejects_unknown_scenario():
    proc = npulse("eval", "no-such-scenario", "--seeds", "1", check=False)
    assert proc.returncode == 1 and "indoor-dark" in proc.stderr
