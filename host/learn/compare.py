"""Measured comparison of the LED detectors on simulated windows: pointnet vs grid vs DBSCAN.

Every detector gets the same windows (``data.iter_windows``: the receiver's detection-filtered
events of the last 20 ms) and is called the way the receiver calls it (grid / DBSCAN on the 2 px
histogram with the receiver's tau, min_cluster_events, eps; clusters sorted by weight, at most
``max_clusters``). Per window the visible LEDs (truth) are matched to the detections (Hungarian,
gate ``gate_px``). Reported per scenario and per group:

- ``det`` detection rate: matched visible LEDs / visible LEDs;
- ``fp/win``: detections matched to no visible LED, per window;
- ``err med`` / ``err p90``: centre error of the matched detections (px);
- ``ms/win``: wall time per window from the window's events to the clusters (this process, CPU).

Run: ``python -m npulse.host.learn.compare [--scenarios uav,lab] [--seeds 100,101] [--duration 3]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from npulse.host.receiver.config import ReceiverConfig
from npulse.host.receiver.detect import detect_dbscan, detect_grid, led_sized

DETECTORS = ("grid", "dbscan", "pointnet", "pointnet-raw")
GATE_PX = 4.0


def run_detector(name: str, win, cfg: ReceiverConfig, learned=None) -> list:
    """Clusters of one window, as the receiver's ``_detect`` gets them."""
    if name in ("grid", "dbscan"):
        b = cfg.bin_px
        w = -(-win.width // b)
        h = -(-win.height // b)
        k = (win.y.astype(np.int64) // b) * w + win.x.astype(np.int64) // b
        cells, counts = np.unique(k, return_counts=True)
        H = np.zeros(w * h, dtype=np.int32)
        H[cells] = counts
        H = H.reshape(h, w)
        if cells.size == 0:
            return []
        if name == "grid":
            cl = detect_grid(H, b, cfg.tau, cfg.min_cluster_events, cells=cells)
        else:
            cl = detect_dbscan(H, b, cfg.tau, cfg.min_cluster_events, cfg.dbscan_eps_px, cfg.dbscan_min_samples,
                               cells=cells)
    elif name == "pointnet":
        cl = learned.detect(win.x, win.y, win.t, win.width, win.height)
    elif name == "pointnet-raw":
        cl = learned.detect(win.x, win.y, win.t, win.width, win.height, refine_centres=False)
    else:
        raise ValueError(name)
    cl = led_sized(cl, cfg.max_cluster_radius_px)
    cl.sort(key=lambda c: -c.weight)
    return cl[: cfg.max_clusters]


def match(clusters, centre: np.ndarray, visible: np.ndarray, gate_px: float = GATE_PX):
    """(visible LEDs, matched, centre errors of the matched, unmatched detections)."""
    vis = np.flatnonzero(visible)
    if not clusters:
        return vis.size, 0, [], 0
    if vis.size == 0:
        return 0, 0, [], len(clusters)
    det = np.array([(c.x, c.y) for c in clusters])
    cost = np.hypot(centre[vis, None, 0] - det[None, :, 0], centre[vis, None, 1] - det[None, :, 1])
    r, c = linear_sum_assignment(cost)
    ok = cost[r, c] <= gate_px
    errs = cost[r, c][ok].tolist()
    return vis.size, int(ok.sum()), errs, len(clusters) - int(ok.sum())


@dataclass
class Tally:
    windows: int = 0
    visible: int = 0
    matched: int = 0
    fp: int = 0
    errs: list = field(default_factory=list)
    seconds: float = 0.0

    def add(self, other: "Tally") -> None:
        self.windows += other.windows
        self.visible += other.visible
        self.matched += other.matched
        self.fp += other.fp
        self.errs += other.errs
        self.seconds += other.seconds

    def row(self) -> dict:
        e = np.asarray(self.errs)
        return {"windows": self.windows, "visible": self.visible,
                "det": self.matched / self.visible if self.visible else float("nan"),
                "fp_per_win": self.fp / self.windows if self.windows else float("nan"),
                "err_med": float(np.median(e)) if e.size else float("nan"),
                "err_p90": float(np.percentile(e, 90)) if e.size else float("nan"),
                "ms_per_win": 1e3 * self.seconds / self.windows if self.windows else float("nan")}


def compare(scenarios, seeds=(100,), duration_s: float = 3.0, stride: int = 2, detectors=DETECTORS,
            weights=None, cfg: ReceiverConfig | None = None, gate_px: float = GATE_PX,
            progress=None) -> dict:
    """{scenario: {detector: Tally}} over the given seeds."""
    from .data import iter_windows
    from .detector import PointNetDetector

    cfg = cfg or ReceiverConfig()
    learned = PointNetDetector.load(weights) if any(d.startswith("pointnet") for d in detectors) else None
    out: dict = {}
    for scn in scenarios:
        res = {d: Tally() for d in detectors}
        for seed in seeds:
            for win in iter_windows(scn, seed, duration_s, stride, cfg):
                for d in detectors:
                    t0 = time.perf_counter()
                    cl = run_detector(d, win, cfg, learned)
                    dt = time.perf_counter() - t0
                    n_vis, n_m, errs, fp = match(cl, win.centre, win.visible, gate_px)
                    tl = res[d]
                    tl.windows += 1
                    tl.visible += n_vis
                    tl.matched += n_m
                    tl.errs += errs
                    tl.fp += fp
                    tl.seconds += dt
        out[scn] = res
        if progress:
            progress(scn, res)
    return out


def _group(name: str) -> str:
    return "uav" if name.startswith("uav") else "lab"


def markdown_table(results: dict) -> str:
    lines = ["| scenarios | detector | windows | visible LEDs | detection rate | FP / window | "
             "centre err median (px) | p90 (px) | ms / window |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|"]

    def fmt(label, det, r):
        lines.append(f"| {label} | {det} | {r['windows']} | {r['visible']} | {r['det']:.3f} | "
                     f"{r['fp_per_win']:.2f} | {r['err_med']:.2f} | {r['err_p90']:.2f} | {r['ms_per_win']:.2f} |")

    groups: dict = {}
    for scn, res in results.items():
        g = groups.setdefault(_group(scn), {})
        for d, tl in res.items():
            g.setdefault(d, Tally()).add(tl)
    for scn, res in results.items():
        for d, tl in res.items():
            fmt(scn, d, tl.row())
    for g, res in groups.items():
        names = ", ".join(s for s in results if _group(s) == g)
        for d, tl in res.items():
            fmt(f"**all {g}** ({names})", d, tl.row())
    return "\n".join(lines)


def main(argv=None) -> int:
    from .data import parse_scenarios

    ap = argparse.ArgumentParser(prog="python -m npulse.host.learn.compare", description=__doc__.split("\n")[0])
    ap.add_argument("--scenarios", default="uav,lab")
    ap.add_argument("--seeds", default="100,101", help="comma-separated simulator seeds (not used in training)")
    ap.add_argument("--duration", type=float, default=3.0, help="seconds simulated per scenario and seed")
    ap.add_argument("--stride", type=int, default=2, help="a window every STRIDE 5-ms steps")
    ap.add_argument("--detectors", default=",".join(DETECTORS))
    ap.add_argument("--weights", default=None, help="pointnet weights (default: the committed model)")
    ap.add_argument("--gate", type=float, default=GATE_PX, help="match gate (px)")
    a = ap.parse_args(argv)
    seeds = [int(s) for s in a.seeds.split(",") if s.strip()]
    dets = [d.strip() for d in a.detectors.split(",") if d.strip()]
    for d in dets:
        if d not in DETECTORS:
            ap.error(f"unknown detector {d!r} ({', '.join(DETECTORS)})")

    def progress(scn, res):
        print(f"# {scn}: " + ", ".join(f"{d} det {tl.row()['det']:.3f}" for d, tl in res.items()), file=sys.stderr)

    res = compare(parse_scenarios(a.scenarios), seeds, a.duration, a.stride, dets, a.weights, gate_px=a.gate,
                  progress=progress)
    print(f"<!-- python -m npulse.host.learn.compare --scenarios {a.scenarios} --seeds {a.seeds} "
          f"--duration {a.duration:g} --stride {a.stride} --gate {a.gate:g} -->")
    print(markdown_table(res))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
