"""Cutting sorted event chunks into packets of a fixed span of event time (bags, dv streams)."""

from __future__ import annotations

import numpy as np


def concat_events(parts: list[np.ndarray]) -> np.ndarray:
    """Concatenate event arrays of one dtype as raw records (numpy's concatenate of a packed
    structured dtype is ~10x slower than copying the bytes)."""
    if len(parts) == 1:
        return parts[0]
    void = np.dtype((np.void, parts[0].dtype.itemsize))
    return np.concatenate([p.view(void) for p in parts]).view(parts[0].dtype)


def packets(chunks, packet_us: int):
    """Cut sorted event chunks into pieces of one ``packet_us`` window of event time each
    (windows aligned to multiples of ``packet_us``; empty windows yield nothing)."""
    rest = None
    for c in chunks:
        if not len(c):
            continue
        a = c if rest is None else concat_events([rest, c])
        t = a["t"]
        last_edge = (int(t[-1]) // packet_us) * packet_us
        edges = np.arange((int(t[0]) // packet_us + 1) * packet_us, last_edge + 1, packet_us)
        cuts = np.searchsorted(t, edges, side="left")
        parts = np.split(a, cuts)
        for p in parts[:-1]:
            if len(p):
                yield p
        rest = parts[-1] if len(parts[-1]) else None
    if rest is not None and len(rest):
        yield rest
