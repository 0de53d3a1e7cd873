"""Pose accuracy against the simulator's ground truth (``uav-mode3`` by default).

For each seed: simulate, decode in mode 3 with the receiver, estimate the pose track, and compare
every good pose with the truth at its time: yaw error (deg, wrapped), altitude error (% of the true
altitude = the body origin's distance along the upward-looking camera's axis), position error (m).
``oracle=True`` feeds the true LED image positions (at the same times, same LEDs) instead of the
receiver's, which separates the PnP's own error from the detection/tracking error.

Run: ``python -m npulse.host.pose.evaluate [--scenario uav-mode3] [--seeds 1,2,3] [--duration 12]``.
"""

from __future__ import annotations

import argparse

import numpy as np

from .camera import camera_from_dict
from .estimate import decode_observations, estimate
from .layout import Layout, load_layout
from .solve import angles_deg
from .track import Observations

DEFAULT_LAYOUT = {"uav": "uav-kite", "panel": "lab-panel"}  # shipped layouts (npulse.data)


def _layout_for(truth: dict) -> Layout:
    from npulse.data import data_file

    return load_layout(data_file("layout", DEFAULT_LAYOUT[truth["rig"]["kind"]]))


def _truth_at(truth: dict, t_us: np.ndarray):
    s = truth["samples"]
    ts = np.asarray(s["t_us"], dtype=np.float64)
    C = np.asarray(s["position_m"])
    rpy = np.asarray(s["rpy_rad"])
    px = np.asarray(s["led_px"])
    pos = np.stack([np.interp(t_us, ts, C[:, i]) for i in range(3)], axis=1)
    yaw = np.degrees(np.interp(t_us, ts, np.unwrap(rpy[:, 2])))
    uv = np.stack([[np.interp(t_us, ts, px[:, j, i]) for i in range(2)] for j in range(px.shape[1])], axis=0)
    return pos, yaw, np.transpose(uv, (2, 0, 1))  # (n, 3), (n,), (n, P, 2)


def _oracle(obs: Observations, truth: dict) -> Observations:
    out = Observations(messages=obs.messages)
    for led, a in obs.by_id.items():
        _, _, uv = _truth_at(truth, a[:, 0])
        out.by_id[led] = np.column_stack([a[:, 0], uv[:, led - 1, :]])
    return out


def evaluate_seed(scenario: str, seed: int, duration_s: float, detector: str = "grid", window_us: int = 20_000,
                  oracle: bool = False) -> dict:

    from npulse.host.receiver import ReceiverConfig
    from npulse.host.sim import World

    w = World(scenario, seed, duration_s)
    truth = w.truth()
    cb = w.cb
    cfg = ReceiverConfig(width=w.cam.width, height=w.cam.height, leds=cb.link.leds, detector=detector)
    obs, rx = decode_observations(w.iter_events(), cb, cfg)
    layout = _layout_for(truth)
    cam = camera_from_dict(truth, f"{scenario} seed {seed} truth")
    rows = {}
    for name, o in (("receiver", obs),) + ((("oracle", _oracle(obs, truth)),) if oracle else ()):
        poses = estimate(o, layout, cam, window_us=window_us)
        good = [p for p in poses if p.good]
        res = {"times": len(poses), "good": len(good),
               "status": {s: sum(p.status == s for p in poses) for s in sorted({p.status for p in poses})}}
        if good:
            t = np.array([p.t_us for p in good], dtype=np.float64)
            pos, yaw, _ = _truth_at(truth, t)
            est_yaw = np.array([angles_deg(p.R)[2] for p in good])
            dyaw = np.abs((est_yaw - yaw + 180.0) % 360.0 - 180.0)
            est = np.array([p.t for p in good])
            dalt = np.abs(est[:, 2] - pos[:, 2]) / pos[:, 2] * 100.0
            res.update(yaw_err_deg=dyaw, alt_err_pct=dalt, pos_err_m=np.linalg.norm(est - pos, axis=1),
                       altitude_m=float(np.mean(pos[:, 2])))
        rows[name] = res
    rows["altitude_m"] = w.altitude_m
    rows["led_id_messages"] = obs.messages
    return rows


def _stats(vals) -> str:
    v = np.asarray(vals)
    if v.size == 0:
        return "—"
    return f"{np.median(v):.2f} / {np.percentile(v, 90):.2f}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m npulse.host.pose.evaluate", description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default="uav-mode3")
    ap.add_argument("--seeds", default="1,2,3")
    ap.add_argument("--duration", type=float, default=12.0)
    ap.add_argument("--detector", default="grid")
    ap.add_argument("--window-ms", type=float, default=20.0)
    ap.add_argument("--no-oracle", action="store_true")
    a = ap.parse_args(argv)
    seeds = [int(s) for s in a.seeds.split(",") if s.strip()]
    print(f"<!-- python -m npulse.host.pose.evaluate --scenario {a.scenario} --seeds {a.seeds} --duration "
          f"{a.duration:g} --detector {a.detector} --window-ms {a.window_ms:g} -->")
    print("| seed | altitude (m) | positions | times | good poses | status | yaw err median / p90 (deg) | "
          "altitude err median / p90 (%) | position err median / p90 (m) |")
    print("|---|---:|---|---:|---:|---|---:|---:|---:|")
    agg: dict = {}
    for seed in seeds:
        r = evaluate_seed(a.scenario, seed, a.duration, a.detector, int(a.window_ms * 1000), not a.no_oracle)
        for name in ("receiver", "oracle"):
            if name not in r:
                continue
            q = r[name]
            g = agg.setdefault(name, {"yaw": [], "alt": [], "pos": [], "times": 0, "good": 0})
            g["times"] += q["times"]
            g["good"] += q["good"]
            for k, src in (("yaw", "yaw_err_deg"), ("alt", "alt_err_pct"), ("pos", "pos_err_m")):
                g[k] += list(q.get(src, []))
            st = ", ".join(f"{k} {v}" for k, v in q["status"].items())
            print(f"| {seed} | {r['altitude_m']:.1f} | {name} | {q['times']} | {q['good']} | {st} | "
                  f"{_stats(q.get('yaw_err_deg', []))} | {_stats(q.get('alt_err_pct', []))} | "
                  f"{_stats(q.get('pos_err_m', []))} |", flush=True)
    for name, g in agg.items():
        print(f"| **all** | | {name} | {g['times']} | {g['good']} | | {_stats(g['yaw'])} | {_stats(g['alt'])} | "
              f"{_stats(g['pos'])} |")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
