"""Issue 12 item 1, the hard geometry: LED mounts on a dark airframe, blade tips at the LEDs, the
randomised sensor preset, occlusion (host/sim/airframe.py, presets.py ``random``)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from npulse.host.sim import World, get_scenario, list_scenarios
from npulse.host.sim.airframe import Airframe, Mount, blade_gap_px, disc_overlap
from npulse.host.sim.errors import SimError
from npulse.host.sim.presets import RANDOM_RANGES, apply_preset, preset_overrides
from npulse.host.sim.props import prop_events
from npulse.host.sim.scene import rot_x, R_LEVEL
from npulse.host.sim.sensor import SensorParams

from _simhelpers import run_world, sim_cli

NEW = ("uav-mode1-near-props", "uav-mode2-near-props", "uav-mode3-near-props", "uav-mode2-body")


@pytest.fixture(scope="module")
def near_worlds():
    """World and truth (no events) of uav-mode2-near-props, seeds 1000..1002, 0.5 s."""
    out = []
    for s in range(1000, 1003):
        w = World("uav-mode2-near-props", s, 0.5)
        out.append((w, w.truth()))
    return out


def test_new_scenarios_listed(capsys):
    names = [n for n, _ in list_scenarios()]
    for n in NEW:
        assert n in names
    assert sim_cli(["simulate", "--list"]) == 0
    out = capsys.readouterr().out
    assert all(n in out for n in NEW)
    for n in NEW[:3]:
        assert get_scenario(n).sensor_preset == "random"
    assert get_scenario("uav-mode2-body").sensor_preset is None


def test_truth_records_blade_distances_and_drawn_sensor(near_worlds):
    w, tr = near_worlds[0]
    s = tr["samples"]
    n = len(s["t_us"])
    gap = np.asarray(s["led_blade_px"])
    assert gap.shape == (n, 4) and np.all(gap >= 0) and np.all(gap <= 40)
    assert len(tr["leds"]["blade_px"]) == 4 and all(set(d) == {"min", "median", "max"} for d in tr["leds"]["blade_px"])
    assert [m["kind"] for m in tr["leds"]["mounts"]] == ["arm", "edge", "arm", "edge"]
    assert tr["sensor_preset"] == "random"
    drawn = tr["sensor_drawn"]
    assert set(drawn) == set(RANDOM_RANGES) == set(tr["sensor_ranges"])
    for k, v in drawn.items():
        lo, hi, _ = RANDOM_RANGES[k]
        assert lo <= v <= hi, k
        assert tr["sensor"][k] == v  # the run used what the truth says it drew
    assert w.sensor.p.refractory_us == drawn["refractory_us"]
    # the per-pixel mismatch follows the drawn thresholds
    assert np.mean(w.sensor.th_on) == pytest.approx(drawn["theta_on"], abs=0.01)
    assert np.std(w.sensor.th_off) == pytest.approx(drawn["theta_sigma"], rel=0.1)


def test_old_uav_truth_has_blade_distances_too():
    tr = World("uav-mode2", 1000, 0.3).truth()
    med = [d["median"] for d in tr["leds"]["blade_px"]]
    assert min(med) > 5  # the kite keeps its LEDs away from the tips (issue 12: "~11 px at 20 m")
    assert tr["airframe"] is None and tr["sensor_preset"] is None and "sensor_drawn" not in tr


def test_random_preset_reproducible_per_seed_and_differs_across_seeds(near_worlds):
    a = World("uav-mode2-near-props", 1000, 0.2)
    assert a.sensor_drawn == near_worlds[0][0].sensor_drawn
    assert np.array_equal(a.sensor.th_on, near_worlds[0][0].sensor.th_on)
    drawn = [w.sensor_drawn for w, _ in near_worlds]
    for k in RANDOM_RANGES:
        assert len({d[k] for d in drawn}) == len(drawn), k
    # an old scenario with --sensor-preset random: the same scene (altitude, messages), another sensor
    b0, b1 = World("uav-mode2", 3, 0.2), World("uav-mode2", 3, 0.2, sensor_preset="random")
    assert b0.altitude_m == b1.altitude_m and b0.edges[0].tolist() == b1.edges[0].tolist()
    assert b1.sensor_drawn is not None and b1.sp != b0.sp
    assert preset_overrides("random") == {}  # the name alone is valid (CLI check)
    with pytest.raises(SimError, match="random"):
        apply_preset(SensorParams(), "random")
    with pytest.raises(SimError, match="random"):
        preset_overrides("no-such-preset")


def _brute_gap(w, k, i):
    """Independent check of blade_gap_px: project a dense grid of the swept annuli, nearest pixel."""
    props = w.rig.props
    R, C = w.rig.motion.pose(np.array([i * 0.01]))
    uv_led = np.asarray(w.truth_cache["samples"]["led_px"])[i, k]
    r = np.linspace(props.hub_m, props.radius_m, 120)
    a = np.linspace(0, 2 * math.pi, 1440, endpoint=False)
    rr, aa = np.meshgrid(r, a)
    best = np.inf
    for j in range(6):
        body = props.centers[j][None, :] + np.column_stack((rr.ravel() * np.cos(aa.ravel()),
                                                            rr.ravel() * np.sin(aa.ravel()), np.zeros(rr.size)))
        uv, _ = w.cam.project(C[0][None, :] + body @ R[0].T)
        best = min(best, float(np.sqrt(((uv - uv_led) ** 2).sum(1)).min()))
    return best


def test_near_props_puts_blade_tips_1_to_3_px_from_two_leds(near_worlds):
    for w, tr in near_worlds:
        med = np.array([d["median"] for d in tr["leds"]["blade_px"]])
        assert np.sum((med >= 1.0) & (med <= 3.0)) >= 2, (w.seed, med)
        gap = np.asarray(tr["samples"]["led_blade_px"])
        near = np.flatnonzero((med >= 1.0) & (med <= 3.0))
        assert np.all(gap[:, near] < 4.0)  # near at every sample, not only in the median
    # the truth's distance agrees with a brute-force projection of the swept discs (grid: <= 0.3 px)
    w, tr = near_worlds[1]
    w.truth_cache = tr
    gap = np.asarray(tr["samples"]["led_blade_px"])
    for k in range(4):
        assert gap[10, k] == pytest.approx(_brute_gap(w, k, 10), abs=0.35)


def test_blade_events_reach_the_near_leds():
    """In the events too: blade events (source 3) within 3.5 px of LEDs 1 and 3."""
    w, ev, src, tr = run_world("uav-mode2-near-props", 1001, 0.03)
    px = np.asarray(tr["samples"]["led_px"])[0]
    pe = ev[src == 3]
    for k in (0, 2):
        d = np.hypot(pe["x"] - px[k, 0], pe["y"] - px[k, 1])
        assert np.count_nonzero(d < 3.5) > 0, k
    fe = ev[src == 4]
    assert fe.size > 0 and tr["event_counts"]["frame"] == fe.size  # the frame's moving edges fire


def test_frame_hides_the_blades_behind_it():
    w = World("uav-mode2-body", 1000, 0.02)
    R, C = w.rig.motion.pose(np.array([0.005]))
    args = (w.rig.props, R[0], C[0], w.cam, w.rayx, w.rayy, w.bg, w.sensor, 0.0, 10_000.0)
    open_ = prop_events(*args, np.random.default_rng(1))[0].size
    hidden = prop_events(*args, np.random.default_rng(1), occluder=lambda pix: (np.ones(pix.size), 0.05))[0].size
    framed = prop_events(*args, np.random.default_rng(1), occluder=w._frame_occluder(R[0], C[0]))[0].size
    assert open_ > 0 and hidden == 0 and 0 < framed < open_


def test_disc_overlap_and_hood_visibility():
    a = 1.5e-3
    assert disc_overlap(a, 1.8e-3, np.array([0.0]))[0] == pytest.approx(math.pi * a * a)
    assert disc_overlap(a, 1.8e-3, np.array([4e-3]))[0] == 0.0
    fr = Airframe((Mount("edge", angle_deg=0.0, recess_m=0.015, aperture_m=0.0018), Mount("arm", 1, gap_m=0.1)))
    leds = fr.led_positions()
    vis = []
    for deg in (0.0, 1.0, 3.0, 6.0, 20.0):  # the drone rolls; the camera 20 m straight below its centre
        R = R_LEVEL @ rot_x(math.radians(deg))
        C = np.array([0.0, 0.0, 20.0])
        pts = (C[None, :] + leds @ R.T)[None]
        vis.append(fr.visible_fraction(R[None], C[None], pts)[0])
    vis = np.array(vis)
    assert vis[0, 0] == pytest.approx(1.0) and np.all(vis[:, 1] == 1.0)  # unhooded: always whole
    assert np.all(np.diff(vis[:, 0]) <= 1e-12) and 0.0 < vis[3, 0] < 0.9 and vis[4, 0] == 0.0


def test_occlusion_reduces_a_leds_events():
    """Same run with and without the hoods: the hooded LED (rim) gives fewer events while partly
    hidden; the unhooded arm LEDs give the same events."""
    scn = get_scenario("uav-mode2-body")
    open_mounts = tuple(replace(m, recess_m=0.0) for m in scn.frame.mounts)
    scn_open = replace(scn, name="uav-mode2-body", frame=replace(scn.frame, mounts=open_mounts))
    edges = [np.arange(1000, 40_000, 500, dtype=np.int64)] * 4  # every LED blinks at 1 kHz
    runs = []
    for s in (scn, scn_open):
        w = World(s, 1002, 0.04, edges=edges)
        parts = list(w.iter_events(with_source=True))
        ev = np.concatenate([e for e, _ in parts])
        src = np.concatenate([q for _, q in parts])
        runs.append((ev[src == 0], w.truth()))
    (ev_h, tr), (ev_o, _) = runs
    vis = np.asarray(tr["samples"]["led_visible"])
    px = np.asarray(tr["samples"]["led_px"])
    assert vis[:, 0].max() < 0.5  # LED 1 is mostly hidden during this run (seed 1002: tilted)
    cnt = []
    for ev in (ev_h, ev_o):
        k = np.clip(ev["t"] // 10_000, 0, len(px) - 1)
        d = np.sqrt(((px[k] - np.stack([ev["x"], ev["y"]], 1)[:, None, :]) ** 2).sum(2))
        cnt.append(np.bincount(d.argmin(1)[d.min(1) < 4], minlength=4))
    assert cnt[0][0] < 0.9 * cnt[1][0]
    assert cnt[0][1] == cnt[1][1] and cnt[0][3] == cnt[1][3]


def test_motor_mount_sits_in_the_blades():
    fr = Airframe((Mount("motor", 2), Mount("arm", 0, gap_m=0.01), Mount("edge", angle_deg=90.0),
                   Mount("arm", 3, gap_m=0.05)))
    w = World(replace(get_scenario("uav-mode2-body"), frame=fr), 1000, 0.1)
    med = [d["median"] for d in w.truth()["leds"]["blade_px"]]
    assert med[0] < 8  # under the motor: only the hub (3.5 cm) between the LED and the blades
    assert med[1] < med[3] < med[2] + 30


def test_cli_simulate_random_preset_records_the_draw(tmp_path, capsys):
    import json

    out = tmp_path / "np.raw"
    assert sim_cli(["simulate", "uav-mode2-body", "--seed", "1000", "--duration", "0.02", "--sensor-preset",
                    "random", "-o", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["sensor_preset"] == "random" and "frame" in summary["by_source"]
    tr = json.loads(out.with_suffix(".json").read_text())
    assert tr["sensor_drawn"] == World("uav-mode2-body", 1000, 0.02, sensor_preset="random").sensor_drawn
    with pytest.raises(SimError, match="random"):  # the error names the presets, random among them
        sim_cli(["simulate", "uav-mode2-body", "--sensor-preset", "nope", "-o", str(out)])


def test_eval_runs_a_new_scenario_with_seed_base(capsys):
    import json

    from npulse.host.cli import main

    assert main(["eval", "uav-mode2-near-props", "--seed-base", "1000", "--seeds", "1", "--duration", "0.03",
                 "--json"]) == 0
    row = json.loads(capsys.readouterr().out.splitlines()[0])
    assert row["scenario"] == "uav-mode2-near-props" and row["seeds"] == [1000]
    assert {"SAR", "MAR", "wrong_ok", "phantom_ok"} <= set(row) and row["runs"][0]["events"] > 0


def test_frame_outline_kernel_matches_numpy_and_the_shapes():
    fr = get_scenario("uav-mode2-body").frame
    rng = np.random.default_rng(0)
    bx, by = rng.uniform(-0.9, 0.9, 20000), rng.uniform(-0.9, 0.9, 20000)
    assert np.array_equal(fr.signed_distance(bx, by), fr.signed_distance_numpy(bx, by))
    mc = fr.motor_centers()
    pts = np.array([[0.0, 0.0], [fr.body_r_m, 0.0], [mc[0, 0], mc[0, 1]], [0.5 * mc[0, 0] - 0.015 * math.sin(math.radians(30)),
                                                            0.5 * mc[0, 1] + 0.015 * math.cos(math.radians(30))],
                    [0.0, 0.9]])
    sd = fr.signed_distance(pts[:, 0], pts[:, 1])
    assert sd[0] == pytest.approx(-fr.body_r_m) and sd[1] == pytest.approx(0.0, abs=1e-12)
    assert sd[2] == pytest.approx(-fr.motor_r_m) and sd[3] == pytest.approx(0.0, abs=1e-12) and sd[4] > 0.1
