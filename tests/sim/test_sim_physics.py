"""Physical sanity: distance scaling, propeller and lamp frequencies, noise, calibration."""

from __future__ import annotations

import math

import numpy as np
import pytest

from npulse.host.sim import SCENARIOS, World, calibrate_report, list_scenarios
from npulse.host.sim.calibrate import simulate_row
from npulse.host.sim.props import disc_pixels

from _simhelpers import run_world


def test_scenario_library():
    names = [n for n, _ in list_scenarios()]
    expect = ["indoor-dark", "indoor-lamps", "uav-mode1", "uav-mode2", "uav-mode3", "uav-mode2-ascii",
              "bench-dense", "uav-two-drones"] + [f"outdoor-d{2 + 0.5 * i:g}" for i in range(27)]
    expect += ["uav-mode1-near-props", "uav-mode2-near-props", "uav-mode3-near-props", "uav-mode2-body"]  # issue 12
    assert sorted(names) == sorted(expect)
    assert SCENARIOS["outdoor-d15"].distance_m == 15.0 and SCENARIOS["outdoor-d2.5"].lens_mm == 5.0
    assert SCENARIOS["uav-mode2-ascii"].scheme == "ascii" and SCENARIOS["uav-mode2-ascii"].mode == 2
    assert all(SCENARIOS[f"uav-mode{m}"].lens_mm == 16.0 for m in (1, 2, 3))


def test_led_events_fall_with_distance():
    counts = []
    for d in (2, 5, 12):
        _, ev, src, _ = run_world(f"outdoor-d{d}", 0, 0.45)
        counts.append(int((src == 0).sum()))
    assert counts[0] > counts[1] > counts[2] > 0
    # 36x less light: the core pixels' log swing shrinks (a log sensor), the halo fades
    assert counts[0] / counts[2] > 1.6


def test_calibration_row_scaling():
    """The calibrated pixel model: fewer events with distance and with frequency."""
    near = simulate_row(1.0, 100, 0)["direct"]
    far = simulate_row(4.0, 100, 0)["direct"]
    fast = simulate_row(1.0, 5000, 0)["direct"]
    assert near > 2.5 * far and near > 10 * fast


def test_propellers_blink_at_blade_rate():
    w, ev, src, tr = run_world("uav-mode1", 4, 0.25)
    props = ev[src == 3]
    assert props.size > 100_000
    # pixels of rotor 0's disc: their OFF events repeat at the blade-passing period 1 / (2 rps)
    R = np.asarray(tr["samples"]["R_body_to_camera"][12])
    C = np.asarray(tr["samples"]["position_m"][12])
    p = w.rig.props
    c = C + R @ p.centers[0]
    pix, r, _, _ = disc_pixels(w.cam, w.rayx, w.rayy, c, R[:, 0], R[:, 1], R[:, 2], p.radius_m, p.hub_m)
    mid = pix[(r > 0.12) & (r < 0.2)]
    off = props[(props["p"] == 0)]
    key = off["y"].astype(np.int64) * 1280 + off["x"]
    sel = np.isin(key, mid)
    dts = []
    for k in np.unique(key[sel])[:300]:
        t = off["t"][key == k]
        d = np.diff(t)
        dts.append(d[d > 1000])
    dt = np.median(np.concatenate(dts))
    assert dt == pytest.approx(1e6 / (2 * p.rps[0]), rel=0.06)


def test_lamp_flicker_at_100hz():
    w, ev, src, _ = run_world("indoor-lamps", 0, 0.3)
    fl = ev[src == 2]
    assert 100_000 < fl.size / 0.3 < 5_000_000  # a realistic density, not every pixel
    on = fl[fl["p"] == 1]  # ON on the rise, OFF on the fall: each polarity at the flicker rate
    h = np.bincount((on["t"] // 500).astype(np.int64))  # 0.5 ms bins
    spec = np.abs(np.fft.rfft(h - h.mean()))
    f = np.fft.rfftfreq(h.size, 500e-6)
    assert f[np.argmax(spec[1:]) + 1] == pytest.approx(100.0, abs=4)


def test_bench_dense_rate():
    w = World("bench-dense", 0, 0.05)
    assert w.flicker.events_per_cycle * w.flicker.freq_hz >= 10e6


def test_noise_rates():
    w, ev, src, _ = run_world("outdoor-d15", 0, 0.3)
    noise = ev[src == 1]
    sp = w.sp
    expect = (sp.shot_rate_hz * w.scn.lighting.shot_scale + sp.leak_rate_hz * math.exp(sp.leak_sigma ** 2 / 2)) * 1280 * 720
    assert noise.size / 0.3 == pytest.approx(expect, rel=0.25)  # plus hot pixels
    hot = np.bincount(noise["y"].astype(np.int64) * 1280 + noise["x"], minlength=1280 * 720)
    assert hot.max() > 10  # hot pixels stand out


def test_calibration_report_quick():
    rep = calibrate_report(quick=True)
    rows = rep["rows"]
    assert len(rows) == 60
    within = sum(r["within_2x"] for r in rows)
    assert within >= 50
    for r in rows:
        assert r["simulated"] >= 0
        assert (r["explanation"] == "") == r["within_2x"]
    assert set(rep["constants"]) == {"led_cd", "halo_alpha", "tau_fo_us"}
