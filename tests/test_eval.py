"""Scoring (SAR / MAR as the paper defines them) and the simulate -> decode -> score loop."""

from __future__ import annotations

import json
from dataclasses import replace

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


def _truth_ab(led=0, transmission=0, t0=1000, symbols=("A", "B")):
    return [TruthCopy(led, transmission, c, t0 + 100_000 * c, t0 + 90_000 + 100_000 * c, symbols) for c in range(3)]


def test_wrong_ok_on_the_same_led_is_counted_and_lowers_mar():
    """A right ok message and, on the same LED at the same time, a wrong ok one: not received."""
    truth = _truth_ab()
    right = _msg((101.0, 99.0), "AB", [("A", "B")] * 3)
    wrong = _msg((99.0, 101.0), "AC", [("A", "C")] * 3)
    s = score(truth, {0: 2}, [right], lambda t: POS)
    assert (s.messages_ok, s.wrong_ok, s.phantom_ok) == (1, 0, 0)
    s = score(truth, {0: 2}, [right, wrong], lambda t: POS)
    assert (s.messages_sent, s.messages_ok, s.wrong_ok, s.phantom_ok) == (1, 0, 1, 0) and s.mar == 0.0
    assert s.details[0]["decoded"] and s.details[0]["wrong_ok_with_it"]
    # a wrong ok message whose content was sent elsewhere in the run is still wrong (spurious_ok misses it)
    truth2 = truth + _truth_ab(led=3, transmission=0, symbols=("A", "C"))
    s = score(truth2, {0: 2}, [right, wrong], lambda t: POS)
    assert (s.wrong_ok, s.spurious_ok, s.messages_ok) == (1, 0, 0)


def test_wrong_ok_on_another_led_lowers_only_that_leds_message():
    truth = _truth_ab(led=0) + _truth_ab(led=1, symbols=("C", "D"))
    a = _msg((100.0, 100.0), "AB", [("A", "B")] * 3)
    b_wrong = _msg((200.0, 100.0), "CE", [("C", "E")] * 3)
    s = score(truth, {0: 2}, [a, b_wrong], lambda t: POS)
    assert (s.messages_sent, s.messages_ok, s.wrong_ok) == (2, 1, 1)


def test_phantom_ok_when_nothing_was_sent():
    truth = _truth_ab(t0=1000)
    later = _msg((100.0, 100.0), "AB", [("A", "B")] * 3, start=2_000_000)  # same content, but nothing sent then
    s = score(truth, {0: 2}, [later], lambda t: POS)
    assert (s.phantom_ok, s.wrong_ok, s.messages_ok) == (1, 0, 0)
    other_led = _msg((100.0, 200.0), "AB", [("A", "B")] * 3)  # LED 2 sent nothing at all
    s = score(truth, {0: 2}, [other_led], lambda t: POS)
    assert (s.phantom_ok, s.wrong_ok) == (1, 0)
    assert s.lies[0]["lie"] == "phantom" and s.lies[0]["led"] == 2


def test_off_led_and_voted_lies_are_checked_against_every_led():
    truth = _truth_ab(led=0) + _truth_ab(led=1, symbols=("C", "D"))
    far_right = _msg((150.0, 150.0), "CD", [("C", "D")] * 3)  # near no LED, content LED 1 sent then: no lie
    far_wrong = _msg((150.0, 150.0), "ZZ", [("Z", "Z")] * 3)
    s = score(truth, {0: 2}, [far_right], lambda t: POS)
    assert (s.wrong_ok, s.phantom_ok) == (0, 0)
    s = score(truth, {0: 2}, [far_wrong], lambda t: POS)
    assert (s.wrong_ok, s.phantom_ok) == (1, 0)
    voted = _msg(None, "ZZ", [("Z", "Z")] * 3, start=5_000_000, kind="voted")
    s = score(truth, {0: 2}, [voted], lambda t: POS)
    assert (s.wrong_ok, s.phantom_ok) == (0, 1)


def test_cut_transmission_counts_as_sent_not_scored():
    cut = _truth_ab(t0=5_000_000)
    got = _msg((100.0, 100.0), "AB", [("A", "B")] * 3, start=5_000_000)
    s = score(_truth_ab(), {0: 2, 1: 2}, [got], lambda t: POS, unscored=[replace(c, transmission=1) for c in cut])
    assert (s.messages_sent, s.phantom_ok, s.wrong_ok) == (1, 0, 0)
    s = score(_truth_ab(), {0: 2}, [got], lambda t: POS)
    assert s.phantom_ok == 1


def test_eval_cli_seed_base_runs_those_seeds_and_reports_lies():
    out = npulse("eval", "outdoor-d3", "--seeds", "2", "--seed-base", "1000", "--duration", "1.2", "--json").stdout
    row = json.loads(out.splitlines()[0])
    assert row["seeds"] == [1000, 1001] and [r["seed"] for r in row["runs"]] == [1000, 1001]
    assert row["wrong_ok"] == sum(r["wrong_ok"] for r in row["runs"])
    assert row["phantom_ok"] == sum(r["phantom_ok"] for r in row["runs"])
    assert all("wrong_ok" in r and "phantom_ok" in r and len(r["lies"]) == r["wrong_ok"] + r["phantom_ok"]
               for r in row["runs"])
    text = npulse("eval", "outdoor-d3", "--seeds", "1", "--seed-base", "7", "--duration", "1.2").stdout
    assert "seed 7" in text and "wrong_ok" in text and "phantom_ok" in text
    proc = npulse("eval", "outdoor-d3", "--seed-base", "-1", check=False)
    assert proc.returncode != 0 and "--seed-base" in proc.stderr
