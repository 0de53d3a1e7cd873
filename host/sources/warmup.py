"""Warm a receiver up before a live source connects: the first messages of a process cost imports
and numba cache loads (measured under py-spy on the uav-mode2 live run at load ~10: ~3.5 s of wall
time inside the first ``Receiver.feed`` calls), and a live stream does not wait, so those seconds
were dropped from the buffer. ``warm_up`` feeds a throwaway receiver a short synthetic scene of
four blinking LEDs and background noise (seeded; nothing of it is kept or reported) so the live
receiver starts with those paid."""

from __future__ import annotations

import time

import numpy as np

from npulse.host.events.dtype import make_events


def blinker_events(width: int = 640, height: int = 480, duration_us: int = 400_000, seed: int = 0) -> np.ndarray:
    """Four 5x5-pixel LEDs toggling at intervals of 1..8 ms (30 events per edge within 150 µs) and
    20,000 uniform noise events, time-ordered (event dtype)."""
    rng = np.random.default_rng(seed)
    xs, ys, ts, ps = [], [], [], []
    for led in range(4):
        cx, cy = (led + 1) * width // 5, height // 2
        t, pol = 1000, 1
        while t < duration_us:
            n = 30
            xs.append(cx + rng.integers(-2, 3, n))
            ys.append(cy + rng.integers(-2, 3, n))
            ts.append(t + np.sort(rng.integers(0, 150, n)))
            ps.append(np.full(n, pol))
            t += int(rng.choice([1000, 2000, 3000, 5000, 8000]))
            pol = 1 - pol
    n = 20_000
    xs.append(rng.integers(0, width, n))
    ys.append(rng.integers(0, height, n))
    ts.append(rng.integers(0, duration_us, n))
    ps.append(rng.integers(0, 2, n))
    x, y, t, p = (np.concatenate(v) for v in (xs, ys, ts, ps))
    order = np.argsort(t, kind="stable")
    return make_events(x[order], y[order], t[order], p[order])


def warm_up(make_receiver, chunk_events: int = 5000) -> dict:
    """Build a receiver with ``make_receiver({"geometry": [640, 480]})``, feed it ``blinker_events``
    in chunks and flush it; returns {"wall_s", "messages"} (the receiver is dropped)."""
    t0 = time.monotonic()
    rx = make_receiver({"geometry": [640, 480]})
    ev = blinker_events()
    n = 0
    for i in range(0, len(ev), chunk_events):
        n += len(rx.feed(ev[i:i + chunk_events]))
    n += len(rx.flush())
    return {"wall_s": round(time.monotonic() - t0, 3), "messages": n}
