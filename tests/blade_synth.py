"""A propeller blade beside a synthetic LED, for receiver tests (small arrays, no simulator).

The blade tip passes ``gap_px`` pixels beside the LED's blob (its rim: ``led_radius`` px from the
centre), once per blade pass (``period_us``): every pixel of the swept patch (``depth_px`` deep
away from the LED, ``span_px`` along the sweep) fires OFF as the dark blade enters it and ON as it
leaves ``dwell_us`` later (the blade's width over its speed: sub-millisecond), ``per_pixel`` events
each with ``spread_us`` of latency. Pass times jitter by ``jitter_us``; the sweep crosses the patch at
``speed_px_per_us``."""

from __future__ import annotations

import numpy as np

from npulse.host.events.dtype import EVENT_DTYPE


def blade(centre: tuple[int, int], gap_px: int, t_end: int, seed: int = 0, led_radius: int = 2,
          period_us: int = 5_000, dwell_us: int = 300, depth_px: int = 6, span_px: int = 6,
          speed_px_per_us: float = 0.05, per_pixel: int = 2, spread_us: float = 40.0, jitter_us: int = 200,
          side: int = 1, t_start: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    cx, cy = centre
    x0 = cx + side * (led_radius + gap_px)
    xs = [x0 + side * i for i in range(depth_px)]
    ys = list(range(cy - span_px, cy + span_px + 1))
    px = np.array([(x, y) for x in xs for y in ys])
    parts = []
    phase = int(rng.integers(0, period_us))
    for t0 in range(t_start + phase, t_end, period_us):
        t0 = t0 + int(rng.integers(-jitter_us, jitter_us + 1))
        t_in = t0 + ((px[:, 1] - ys[0]) / speed_px_per_us).astype(np.int64)
        n = px.shape[0] * per_pixel
        t_on = np.repeat(t_in, per_pixel) + rng.exponential(spread_us, n).astype(np.int64)
        t_off = np.repeat(t_in + dwell_us, per_pixel) + rng.exponential(spread_us, n).astype(np.int64)
        ev = np.empty(2 * n, dtype=EVENT_DTYPE)
        ev["x"] = np.tile(np.repeat(px[:, 0], per_pixel), 2)
        ev["y"] = np.tile(np.repeat(px[:, 1], per_pixel), 2)
        ev["t"] = np.concatenate([t_on, t_off])
        ev["p"] = np.concatenate([np.zeros(n, np.int8), np.ones(n, np.int8)])
        parts.append(ev)
    if not parts:
        return np.zeros(0, dtype=EVENT_DTYPE)
    ev = np.concatenate(parts)
    ev = ev[(ev["x"] >= 0) & (ev["y"] >= 0)]
    return ev[np.argsort(ev["t"], kind="stable")]
