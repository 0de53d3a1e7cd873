"""Shared helpers of the simulator tests (module name kept unique across test folders)."""

from __future__ import annotations

import numpy as np

from npulse.host.sim import World

EV_FIELDS = ("x", "y", "t", "p")


def run_world(name: str, seed: int, duration: float, **kw):
    """(world, events, source tags, truth) of a run."""
    w = World(name, seed, duration, **kw)
    parts = list(w.iter_events(with_source=True))
    if parts:
        ev = np.concatenate([e for e, _ in parts])
        src = np.concatenate([s for _, s in parts])
    else:
        from npulse.host.events.dtype import EVENT_DTYPE

        ev = np.zeros(0, EVENT_DTYPE)
        src = np.zeros(0, np.int8)
    return w, ev, src, w.truth()


def led_region(ev: np.ndarray, truth: dict, margin: float = 12.0) -> np.ndarray:
    """The events inside the bounding box of all LED positions (plus a margin)."""
    px = np.asarray(truth["samples"]["led_px"], dtype=float)
    x0, y0 = px[..., 0].min() - margin, px[..., 1].min() - margin
    x1, y1 = px[..., 0].max() + margin, px[..., 1].max() + margin
    m = (ev["x"] >= x0) & (ev["x"] <= x1) & (ev["y"] >= y0) & (ev["y"] <= y1)
    return ev[m]


def near_led(ev: np.ndarray, truth: dict, radius: float):
    """(index of the nearest LED, distance) of every event at its time."""
    ts = np.asarray(truth["samples"]["t_us"])
    px = np.asarray(truth["samples"]["led_px"], dtype=float)
    k = np.clip(np.searchsorted(ts, ev["t"]), 0, len(ts) - 1)
    xy = np.stack([ev["x"], ev["y"]], 1).astype(float)
    d = np.sqrt(((px[k] - xy[:, None, :]) ** 2).sum(2))
    return d.argmin(1), d.min(1)


def same_events(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and all(np.array_equal(a[f], b[f]) for f in EV_FIELDS)


def sim_cli(argv: list[str]) -> int:
    """``npulse simulate``/``calibrate`` (``host/sim/cli.py``) parsed and run in this process."""
    import argparse

    from npulse.host.sim.cli import register

    ap = argparse.ArgumentParser(prog="npulse")
    sub = ap.add_subparsers(dest="command")
    register(sub)
    args = ap.parse_args(argv)
    return args.func(args)
