"""Files (EVT 3.0 + JSON truth), the CLI, --edges, and bad inputs."""

from __future__ import annotations

import json

import pytest

from npulse.host.events import read_events
from npulse.host.sim import (SCENARIOS, SimError, UnknownScenarioError, World, simulate, truth_path,
                             write_simulation)
from npulse.protocol.errors import NpulseError, TimelineError
from npulse.protocol.generated import Paper90Codec
from npulse.protocol.messages import mode3_ids
from npulse.protocol.timeline import build_timeline

from _simhelpers import same_events, sim_cli


def test_write_read_back(tmp_path):
    out = tmp_path / "run.raw"
    truth = write_simulation("indoor-lamps", 3, 0.25, out)
    mem = simulate("indoor-lamps", 3, 0.25)
    ev, meta = read_events(out)
    assert same_events(ev, mem.events)
    assert truth["events_file"]["count"] == ev.size == mem.events.size
    assert meta["geometry"] == [1280, 720] and meta["geometry_source"] == "header"
    assert meta["header"]["npulse_sim_scenario"] == "indoor-lamps"
    tj = json.loads(truth_path(out).read_text())
    assert tj["scenario"] == "indoor-lamps" and tj["seed"] == 3
    assert tj["led_edges_us"] == mem.truth["led_edges_us"]
    assert tj["event_counts"]["total"] == ev.size
    assert truth_path(out).name == "run.json"


def test_cli_list(capsys):
    assert sim_cli(["simulate", "--list"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == len(SCENARIOS)
    assert all(len(ln.split(None, 1)) == 2 for ln in lines)


def test_cli_simulate(tmp_path, capsys):
    out = tmp_path / "o.raw"
    assert sim_cli(["simulate", "outdoor-d9.5", "--seed", "4", "--duration", "0.2", "-o", str(out), "--json"]) == 0
    summ = json.loads(capsys.readouterr().out)
    assert summ["events"] > 0 and (tmp_path / "o.json").is_file()
    ev, _ = read_events(out)
    assert ev.size == summ["events"]


def test_edges_csv(tmp_path):
    cb = Paper90Codec.codebook()
    tl = build_timeline(cb, [mode3_ids(cb, start_us=50_000)], "dynamic")
    csv = tmp_path / "edges.csv"
    tl.to_csv(csv)
    res = simulate("outdoor-d3", 0, 0.3, edges=csv)
    assert res.truth["led_edges_us"] == [e.tolist() for e in tl.edges]
    assert res.truth["timeline_source"].startswith("edges-csv:")
    assert res.truth["transmissions"] == []
    # ON events at the LEDs after each rising edge
    w = World("outdoor-d3", 0, 0.3, edges=csv)
    n_led = sum(int((s == 0).sum()) for _, s in w.iter_events(with_source=True))
    assert n_led > 1000


def test_unknown_scenario():
    with pytest.raises(UnknownScenarioError) as ei:
        simulate("outdoor-d99", 0, 0.1)
    msg = str(ei.value)
    assert "outdoor-d99" in msg and "uav-mode2-ascii" in msg and "indoor-dark" in msg
    assert isinstance(ei.value, NpulseError)


@pytest.mark.parametrize("kw", [{"duration_s": -1}, {"duration_s": 0}, {"duration_s": float("nan")},
                                {"duration_s": "x"}, {"seed": -3}, {"seed": 1.5}])
def test_bad_parameters(kw):
    args = {"scenario": "outdoor-d2", "seed": 0, "duration_s": 0.1}
    args.update(kw)
    with pytest.raises(SimError):
        World(**args)


def test_bad_edges(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("led,t_us,level\n0,100,1\n0,50,0\n")
    with pytest.raises(TimelineError):
        simulate("outdoor-d2", 0, 0.1, edges=bad)
    hdr = tmp_path / "hdr.csv"
    hdr.write_text("a,b,c\n")
    with pytest.raises(TimelineError, match="header"):
        simulate("outdoor-d2", 0, 0.1, edges=hdr)
    with pytest.raises(SimError, match="cannot read"):
        simulate("outdoor-d2", 0, 0.1, edges=tmp_path / "missing.csv")
    five = tmp_path / "five.csv"
    five.write_text("led,t_us,level\n4,100,1\n4,200,0\n")
    with pytest.raises(SimError, match="5 LEDs"):
        simulate("outdoor-d2", 0, 0.1, edges=five)
    binf = tmp_path / "bin.csv"
    binf.write_bytes(b"\xff\xfe\x00\x01garbage")
    with pytest.raises(NpulseError):
        simulate("outdoor-d2", 0, 0.1, edges=binf)


def test_cli_errors(tmp_path):
    with pytest.raises(SimError, match="scenario"):
        sim_cli(["simulate", "-o", str(tmp_path / "x.raw")])
    with pytest.raises(SimError, match="-o"):
        sim_cli(["simulate", "indoor-dark"])
    with pytest.raises(UnknownScenarioError):
        sim_cli(["simulate", "nope", "-o", str(tmp_path / "x.raw")])


def test_cli_calibrate(tmp_path, capsys):
    md = tmp_path / "cal.md"
    assert sim_cli(["calibrate", "--report", "--quick", "--json", "--markdown", str(md)]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["summary"]["rows"] == 60
    text = md.read_text()
    assert text.count("\n|") >= 61 and "within 2x" in text
