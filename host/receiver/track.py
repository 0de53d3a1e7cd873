"""Tracking-by-detection: Hungarian association of clusters to tracks with a constant-velocity
model (alpha-beta filter), so a LED keeps its track through motion, vibration and dropouts."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from .detect import Cluster


@dataclass
class Track:
    id: int
    x: float
    y: float
    vx: float = 0.0  # px per µs
    vy: float = 0.0
    last_seen_us: int = 0
    born_us: int = 0
    hits: int = 1
    weight: int = 0
    radius: float = 1.0
    led_id: int | None = None  # set once the track decodes a mode-3 LED ID
    last_edge_us: int | None = None  # last time its pixels produced an edge: then it is "locked"
    history: list[tuple[int, float, float]] = field(default_factory=list)

    def predict(self, t_us: int) -> tuple[float, float]:
        dt = t_us - self.last_seen_us
        return self.x + self.vx * dt, self.y + self.vy * dt


class Tracker:
    def __init__(self, gate_px: float, timeout_us: int, position_gain: float, velocity_gain: float,
                 history_every_us: int = 10_000, lock_us: int = 4_000_000, merge_px: float = 4.0):
        self.lock_us = lock_us
        self.merge_px = merge_px
        self.gate = gate_px
        self.timeout = timeout_us
        self.a, self.b = position_gain, velocity_gain
        self.tracks: list[Track] = []
        self.next_id = 0
        self.history_every = history_every_us

    def locked(self, tr: Track, t_us: int) -> bool:
        return tr.last_edge_us is not None and t_us - tr.last_edge_us <= self.lock_us

    def update(self, clusters: list[Cluster], t_us: int) -> list[Track]:
        """Associate this step's clusters (detected at ``t_us``); returns the live tracks.

        A locked track (one whose pixels produced edges within ``lock_us``) is not moved by
        clusters — while its LED is dark, the clusters near it are other things (propellers) —
        but absorbs the one cluster nearest to it within the gate (its own LED's); it is moved by
        the centroid of its own burst events instead (``follow``)."""
        free = list(clusters)
        for tr in self.tracks:  # each locked track absorbs the one nearest cluster within the gate
            if not self.locked(tr, t_us) or not free:
                continue
            px, py = tr.predict(t_us)
            d = [np.hypot(c.x - px, c.y - py) for c in free]
            i = int(np.argmin(d))
            if d[i] <= self.gate:
                free.pop(i)
                tr.last_seen_us = t_us
        clusters = free
        live = [tr for tr in self.tracks if not self.locked(tr, t_us)]
        tracks = live
        if tracks and clusters:
            pred = np.array([tr.predict(t_us) for tr in tracks])
            det = np.array([(c.x, c.y) for c in clusters])
            cost = np.hypot(pred[:, None, 0] - det[None, :, 0], pred[:, None, 1] - det[None, :, 1])
            rows, cols = linear_sum_assignment(cost)
            matched_t, matched_c = set(), set()
            for r, c in zip(rows, cols):
                if cost[r, c] > self.gate:
                    continue
                self._correct(tracks[r], clusters[c], t_us, pred[r])
                matched_t.add(r)
                matched_c.add(c)
            new = [c for i, c in enumerate(clusters) if i not in matched_c]
        else:
            new = list(clusters)
        tracks = self.tracks
        for c in new:
            self.tracks.append(Track(self.next_id, c.x, c.y, last_seen_us=t_us, born_us=t_us, weight=c.weight,
                                     radius=c.radius, history=[(t_us, c.x, c.y)]))
            self.next_id += 1
        self.tracks = [tr for tr in self._merge(self.tracks) if t_us - tr.last_seen_us <= self.timeout]
        return self.tracks

    def _merge(self, tracks: list[Track]) -> list[Track]:
        """Two tracks closer than ``merge_px`` are one LED: the younger one is dropped."""
        keep: list[Track] = []
        for tr in sorted(tracks, key=lambda t: (t.born_us, t.id)):
            if all(np.hypot(tr.x - k.x, tr.y - k.y) >= self.merge_px for k in keep):
                keep.append(tr)
        return sorted(keep, key=lambda t: t.id)

    def follow(self, tr: Track, x: float, y: float, t_us: int) -> None:
        """Move a track to the centroid of the events that made its edges in this step."""
        tr.x += self.a * (x - tr.x)
        tr.y += self.a * (y - tr.y)
        tr.vx = tr.vy = 0.0
        tr.last_edge_us = t_us
        tr.last_seen_us = t_us
        if not tr.history or t_us - tr.history[-1][0] >= self.history_every:
            tr.history.append((t_us, tr.x, tr.y))

    def _correct(self, tr: Track, c: Cluster, t_us: int, pred) -> None:
        dt = max(t_us - tr.last_seen_us, 1)
        rx, ry = c.x - pred[0], c.y - pred[1]
        tr.x = pred[0] + self.a * rx
        tr.y = pred[1] + self.a * ry
        if dt < 200_000:  # velocity only from short gaps: a LED dark for long says nothing of motion
            tr.vx += self.b * rx / dt
            tr.vy += self.b * ry / dt
        else:
            tr.vx = tr.vy = 0.0
        tr.last_seen_us = t_us
        tr.hits += 1
        tr.weight = c.weight
        tr.radius = c.radius
        if not tr.history or t_us - tr.history[-1][0] >= self.history_every:
            tr.history.append((t_us, tr.x, tr.y))
