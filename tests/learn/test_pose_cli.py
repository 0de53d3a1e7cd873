"""End to end: a short simulated mode-3 flight -> ``npulse pose`` (JSON, text, plot) and bad input."""

import json
from pathlib import Path

import numpy as np
import pytest

from _learnposehelpers import run_cli

ROOT = Path(__file__).resolve().parents[2]
KITE = str(ROOT / "codebooks" / "layouts" / "uav-kite.yaml")


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    from npulse.host.sim import write_simulation

    d = tmp_path_factory.mktemp("pose")
    raw = d / "m3.raw"
    truth = write_simulation("uav-mode3", seed=7, duration_s=0.35, out_raw=raw)
    return raw, truth


def test_pose_json_matches_the_truth(flight, capsys):
    raw, truth = flight
    assert run_cli(["pose", str(raw), "--layout", KITE, "--json"]) == 0
    lines = [json.loads(s) for s in capsys.readouterr().out.splitlines()]
    summary = lines[-1]
    assert summary["summary"] and summary["good"] >= 2 and summary["camera"].endswith("m3.json")
    s = truth["samples"]
    ts = np.asarray(s["t_us"])
    yaw_truth = np.degrees(np.asarray(s["rpy_rad"])[:, 2])
    alt_truth = np.asarray(s["position_m"])[:, 2]
    good = [p for p in lines[:-1] if p["status"] in ("ok", "ambiguous-tilt")]
    assert good
    for p in good:
        k = int(np.argmin(abs(ts - p["t_us"])))
        assert abs((p["yaw_deg"] - yaw_truth[k] + 180) % 360 - 180) < 2.0
        assert abs(p["altitude_m"] - alt_truth[k]) / alt_truth[k] < 0.03
    for p in lines[:-1]:
        if p["status"] not in ("ok", "ambiguous-tilt"):
            assert "position_m" not in p and p.get("reason")


def test_pose_text_and_plot(flight, capsys, tmp_path):
    raw, truth = flight
    png = tmp_path / "top.png"
    cam = raw.with_suffix(".json")
    assert run_cli(["pose", str(raw), "--layout", KITE, "--camera", str(cam), "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "good poses of" in out and "yaw" in out
    assert png.stat().st_size > 10_000


def test_pose_bad_input(flight, capsys, tmp_path):
    raw, _ = flight
    three = tmp_path / "three.yaml"
    three.write_text("leds:\n  1: [0, 0, 0]\n  2: [0.1, 0, 0]\n  3: [0, 0.1, 0]\n")
    assert run_cli(["pose", str(raw), "--layout", str(three)]) == 1
    assert "has 3 LEDs" in capsys.readouterr().err
    bad = tmp_path / "bad.yaml"
    bad.write_text("leds:\n  1: [0, 0, 0]\n  2: [0.1, 0, 0]\n  3: [0.2, 0, 0]\n  4: [0.3, 0, 0]\n")
    assert run_cli(["pose", str(raw), "--layout", str(bad)]) == 1
    assert f"{bad}:2: degenerate layout" in capsys.readouterr().err
    lone = tmp_path / "lone.raw"
    lone.write_bytes(raw.read_bytes())  # no truth JSON next to it
    assert run_cli(["pose", str(lone), "--layout", KITE]) == 1
    assert "no camera intrinsics" in capsys.readouterr().err
