"""Sensor bias presets (``--sensor-preset``) and fast codebooks (``--codebook``) in the simulator
(issue 14, items 2 and 3)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from npulse.host.sim import SimError, World, simulate
from npulse.host.sim.calibrate import HF_BAND_HZ, calibrate_report, load_reference
from npulse.host.sim.presets import PRESETS, apply_preset, preset_overrides
from npulse.host.sim.sensor import SensorParams
from npulse.protocol.codebook import load_codebook

from _simhelpers import sim_cli

ROOT = Path(__file__).resolve().parents[2]
FAST_DIR = ROOT / "codebooks" / "fast"


def test_presets_named_and_documented():
    for name in ("fast", "imx636-default", "imx636-low-noise", "imx636-fast", "imx636-bench-100khz"):
        desc, over = PRESETS[name]
        assert desc and set(over) <= set(SensorParams().to_dict())
    fast = apply_preset(SensorParams(), "fast")
    assert fast.refractory_us == 1.0 and fast.theta_on == fast.theta_off == 0.25
    assert apply_preset(SensorParams(), "imx636-fast") == fast
    low = apply_preset(SensorParams(), "imx636-low-noise")
    assert low.refractory_us == 300.0 and low.theta_on == 0.4
    with pytest.raises(SimError, match="unknown sensor preset 'nope'.*fast"):
        preset_overrides("nope")


def test_preset_replaces_scenario_biases_and_truth_records_it():
    w = World("uav-mode1", 0, 0.05)
    assert w.sp.refractory_us == 300.0  # the UAV's own bias tuning
    wf = World("uav-mode1", 0, 0.05, sensor_preset="fast")
    assert wf.sp.refractory_us == 1.0 and wf.sp.theta_on == 0.25
    t = wf.truth()
    assert t["sensor_preset"] == "fast" and t["sensor"]["refractory_us"] == 1.0
    assert World("uav-mode1", 0, 0.05).truth()["sensor_preset"] is None


def test_fast_preset_gives_more_led_events_than_low_noise_at_short_pulses():
    """At t_p = 250 µs the UAV's 300 µs refractory lets each LED pixel fire at most once per pulse
    period; the fast preset's 1 µs does not limit it."""
    cb = load_codebook(FAST_DIR / "paper-90-tp250us.yaml")
    a = simulate("indoor-dark", 2, 0.4, codebook=cb, sensor_preset="imx636-low-noise").truth["event_counts"]["led"]
    b = simulate("indoor-dark", 2, 0.4, codebook=cb, sensor_preset="fast").truth["event_counts"]["led"]
    assert b > 1.5 * a > 0


@pytest.mark.parametrize("tp", [1000, 500, 300, 250, 100])
def test_fast_codebooks_are_the_paper_symbols_at_shorter_pulses(tp):
    paper = load_codebook(ROOT / "codebooks" / "paper-90.yaml")
    cb = load_codebook(FAST_DIR / f"paper-90-tp{tp}us.yaml")
    assert [(s.name, s.kind, s.pulses, s.text) for s in cb.symbols] == \
        [(s.name, s.kind, s.pulses, s.text) for s in paper.symbols]
    L, P = cb.link, paper.link
    assert L.pulse_period_us == tp and 0 < L.pulse_on_us < tp
    assert (L.symbol_off_periods, L.message_gap_periods, L.transmission_gap_periods, L.redundancy, L.leds) == \
        (P.symbol_off_periods, P.message_gap_periods, P.transmission_gap_periods, P.redundancy, P.leds)
    assert cb.sensors == paper.sensors


def test_cli_simulate_with_fast_codebook_and_preset(tmp_path, capsys):
    out = tmp_path / "f.raw"
    cbf = FAST_DIR / "paper-90-tp100us.yaml"
    assert sim_cli(["simulate", "indoor-dark", "--seed", "5", "--duration", "0.3", "--codebook", str(cbf),
                 "--sensor-preset", "fast", "-o", str(out), "--json"]) == 0
    summ = json.loads(capsys.readouterr().out)
    assert summ["codebook"] == "paper-90-tp100us" and summ["sensor_preset"] == "fast"
    truth = json.loads((tmp_path / "f.json").read_text())
    assert truth["sensor_preset"] == "fast" and truth["codebook"]["link"]["pulse_period_us"] == 100
    e = np.asarray(truth["led_edges_us"][0])
    assert e.size > 10 and np.min(np.diff(e)) == 50  # 50 µs halves
    with pytest.raises(SimError, match="unknown sensor preset"):
        sim_cli(["simulate", "indoor-dark", "--sensor-preset", "nope", "-o", str(tmp_path / "x.raw")])


def test_calibrate_report_with_preset_summarises_the_high_frequency_rows():
    rows = [r for r in load_reference() if r.rotation_deg == 0 and r.distance_m == 2.0
            and r.frequency_hz in (100.0, 1000.0, 10000.0)]
    rep = calibrate_report(rows=rows, sensor_preset="fast")
    assert rep["sensor_preset"] == "fast" and rep["sensor"]["refractory_us"] == 1.0
    assert rep["summary"]["rows"] == 3
    assert rep["summary_hf"]["rows"] == 2 and rep["hf_band_hz"] == list(HF_BAND_HZ)
    base = calibrate_report(rows=rows)
    assert base["sensor_preset"] is None and base["sensor"]["refractory_us"] == 10.0
    # 1 µs refractory: more events than 10 µs over these rows (the preset is really simulated)
    assert sum(a["simulated_direct"] for a in rep["rows"]) > sum(b["simulated_direct"] for b in base["rows"])
