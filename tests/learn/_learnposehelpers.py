"""Helpers of the learn/pose tests (a unique module name: no clash with other test helpers)."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from npulse.host.events.dtype import EVENT_DTYPE
from npulse.protocol.errors import NpulseError


def run_cli(argv, capsys=None) -> int:
    """Run ``npulse`` with only the learn and pose subcommands registered (as host/cli.py does)."""
    from npulse.host.learn import cli as learn_cli
    from npulse.host.pose import cli as pose_cli

    ap = argparse.ArgumentParser(prog="npulse")
    sub = ap.add_subparsers(dest="command")
    learn_cli.register(sub)
    pose_cli.register(sub)
    args = ap.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except NpulseError as exc:
        print(f"npulse: error: {exc}", file=sys.stderr)
        return 1


def blob_window(centres, rng, per_led=60, clutter=3000, width=1280, height=720, sigma=0.7, box=None):
    """Synthetic detection window: Gaussian LED blobs at ``centres`` plus uniform clutter in ``box``
    (x0, y0, x1, y1) around them."""
    xs, ys = [], []
    for cx, cy in centres:
        xs.append(np.round(rng.normal(cx, sigma, per_led)))
        ys.append(np.round(rng.normal(cy, sigma, per_led)))
    if clutter:
        c = np.asarray(centres, dtype=float)
        x0, y0, x1, y1 = box or (c[:, 0].min() - 60, c[:, 1].min() - 60, c[:, 0].max() + 60, c[:, 1].max() + 60)
        xs.append(np.round(rng.uniform(x0, x1, clutter)))
        ys.append(np.round(rng.uniform(y0, y1, clutter)))
    x = np.clip(np.concatenate(xs), 0, width - 1).astype(np.uint16)
    y = np.clip(np.concatenate(ys), 0, height - 1).astype(np.uint16)
    t = np.sort(rng.integers(0, 20_000, x.size)).astype(np.int64)
    return x, y, t


def events(x, y, t, p=None) -> np.ndarray:
    ev = np.zeros(len(x), dtype=EVENT_DTYPE)
    ev["x"], ev["y"], ev["t"] = x, y, t
    ev["p"] = 1 if p is None else p
    return ev
