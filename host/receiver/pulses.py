"""Edge extraction per track: raw polarity events near a LED -> its ON/OFF edge times (µs).

A rising edge is a burst of ON events (at least ``burst_min`` within ``burst_us``) while the LED is
believed OFF; a falling edge is a burst of OFF events while it is ON. The edge time is the first
event of the burst; events of the current level within ``t_on`` of its edge are that burst's tail.
A burst of the polarity the LED already has (later than that) means an edge was missed: the
missing edge is inserted ``t_on`` after (or before) the last one, so one lost burst does not merge
two pulses. State is carried across calls, so chunking does not change the result.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# state columns per track
S_LEVEL, S_CAND_T, S_CAND_POL, S_CAND_N, S_LAST_EDGE = range(5)
NSTATE = 5


def new_state(n_tracks: int) -> np.ndarray:
    st = np.zeros((n_tracks, NSTATE), dtype=np.int64)
    st[:, S_CAND_T] = -(2**62)
    st[:, S_CAND_POL] = -1
    st[:, S_LAST_EDGE] = -(2**62)
    return st


@njit(cache=True)
def _extract(track, t, p, state, burst_us, burst_min, t_on, out_track, out_t, out_level):
    n_out = 0
    for i in range(t.size):
        k = track[i]
        if k < 0:
            continue
        ti = t[i]
        pol = 1 if p[i] > 0 else 0
        if pol == state[k, 0] and ti - state[k, 4] < t_on:
            continue  # the tail of the burst that made the current edge
        cand_t = state[k, 1]
        cand_pol = state[k, 2]
        if cand_pol != pol or ti - cand_t > burst_us:
            state[k, 1] = ti
            state[k, 2] = pol
            state[k, 3] = 1
        else:
            state[k, 3] += 1
        if state[k, 3] == burst_min:
            edge_t = state[k, 1]
            level = state[k, 0]
            if pol == level:
                # the opposite edge was missed: insert it at its nominal place
                fill = state[k, 4] + t_on if pol == 1 else edge_t - t_on
                if fill <= state[k, 4]:
                    fill = state[k, 4] + 1
                if fill >= edge_t:
                    fill = edge_t - 1
                out_track[n_out] = k
                out_t[n_out] = fill
                out_level[n_out] = 1 - pol
                n_out += 1
            out_track[n_out] = k
            out_t[n_out] = edge_t
            out_level[n_out] = pol
            n_out += 1
            state[k, 0] = pol
            state[k, 4] = edge_t
    return n_out


def extract_edges(track: np.ndarray, t: np.ndarray, p: np.ndarray, state: np.ndarray, burst_us: int,
                  burst_min: int, t_on: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(track index, edge time, level) of every edge found in these events (time-ordered)."""
    cap = 2 * t.size + 2
    out_track = np.empty(cap, dtype=np.int64)
    out_t = np.empty(cap, dtype=np.int64)
    out_level = np.empty(cap, dtype=np.int8)
    n = _extract(track.astype(np.int64), t, p, state, burst_us, burst_min, t_on, out_track, out_t, out_level)
    return out_track[:n], out_t[:n], out_level[:n]
