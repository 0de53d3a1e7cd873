"""A minimal LED renderer for receiver tests: each edge of the protocol timeline becomes a burst of
events (ON for rising, OFF for falling) on the pixels of a small blob, with latency jitter, plus
uniform background noise. Far simpler than the simulator (host/sim), on purpose: it isolates the
receiver's logic from sensor realism."""

from __future__ import annotations

import numpy as np

from npulse.host.events.dtype import EVENT_DTYPE



def events(x, y, t, p) -> np.ndarray:
    """An event array (the project's dtype) from its four columns."""
    ev = np.empty(len(t), dtype=EVENT_DTYPE)
    ev["x"], ev["y"], ev["t"], ev["p"] = x, y, t, p
    return ev


def render(edges: list[np.ndarray], positions: list[tuple[float, float]], seed: int = 0, radius: int = 2,
           per_pixel: int = 2, latency_us: float = 80.0, noise_hz: float = 2000.0, size=(1280, 720),
           t_end: int | None = None, drop: float = 0.0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    parts = []
    offs = [(dx, dy) for dx in range(-radius, radius + 1) for dy in range(-radius, radius + 1)
            if dx * dx + dy * dy <= radius * radius]
    for e, (cx, cy) in zip(edges, positions):
        if e.size == 0:
            continue
        level = (1 - np.arange(e.size) % 2).astype(np.int8)
        for dx, dy in offs:
            n = per_pixel
            t = np.repeat(e, n) + rng.exponential(latency_us, e.size * n).astype(np.int64)
            p = np.repeat(level, n)
            keep = rng.random(t.size) >= drop
            ev = np.empty(int(keep.sum()), dtype=EVENT_DTYPE)
            ev["x"], ev["y"], ev["t"], ev["p"] = int(cx + dx), int(cy + dy), t[keep], p[keep]
            parts.append(ev)
    last = max((int(e[-1]) for e in edges if e.size), default=0)
    t_end = last + 50_000 if t_end is None else t_end
    n_noise = rng.poisson(noise_hz * t_end / 1e6)
    noise = np.empty(n_noise, dtype=EVENT_DTYPE)
    noise["x"] = rng.integers(0, size[0], n_noise)
    noise["y"] = rng.integers(0, size[1], n_noise)
    noise["t"] = rng.integers(0, t_end, n_noise)
    noise["p"] = rng.integers(0, 2, n_noise)
    parts.append(noise)
    ev = np.concatenate(parts)
    return ev[np.argsort(ev["t"], kind="stable")]
