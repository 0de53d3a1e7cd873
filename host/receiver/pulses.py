"""Edge extraction per track: raw polarity events near a LED -> its ON/OFF edge times (µs).

A rising edge is a burst of ON events while the LED is believed OFF; a falling edge a burst of OFF
events while it is ON. A burst is at least ``need`` events of one polarity within ``burst_us`` on
the LED's own pixels, those within ``offset_px`` of the track's centre (spatial coincidence: a LED's
burst is centred on its blob, a propeller blade sweeping the edge of the disc is not), or a strong
burst anywhere in the disc (three quarters of the LED's mean burst: the LED moved); ``need`` adapts
to the LED: a quarter of the running mean burst size of the track (at least ``burst_min``, at most
16), so a bright LED is not fooled by noise events that fall in its disc. The edge time is that of
event ``need // 2 + 1`` of the burst (its middle, at least the second: a stray event just before the
burst does not move it); events of the current level within ``t_p - guard_us`` of its edge are that
burst's tail (a new burst of that level cannot come sooner), and events of the other polarity within
``guard_us`` of it are the late tail of the transition before (a LED's events keep coming for up to
a millisecond after its edge). A burst of the polarity the LED already has (later than that, and at
least three quarters of the mean burst, uncapped: the slow decay after a transition, long in a dark
room, is no burst) means an edge was missed: the missing edge is inserted ``t_on`` after (or before)
the last one, so one lost burst does not merge two pulses. All state is carried across calls, so
chunking does not change the result.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# state columns per track
(S_LEVEL, S_CAND_T, S_CAND_POL, S_CAND_N, S_LAST_EDGE, S_BURST_N, S_MEAN16, S_SX, S_SY, S_SN, S_CSX, S_CSY, S_RISE,
 S_GOOD, S_CAND_MID, S_CN, S_CMID, S_CCX, S_CCY, S_OSX, S_OSY, S_OSN) = range(22)
NSTATE = 22  # S_SX, S_SY, S_SN: sums of x, y and count of the events in accepted bursts (the LED's
# own pixels); S_CSX, S_CSY: sums of x, y of the candidate burst's events; S_RISE: the last rising
# edge found from a burst (not inserted); S_GOOD: the last fall that ended a good pulse; S_CAND_MID:
# the time of the candidate's middle event of the first ``need`` (a strong burst's edge time);
# S_CN, S_CMID, S_CCX, S_CCY: the same for its centred events (within ``offset_px`` of the centre);
# S_OSX, S_OSY, S_OSN: sums of x, y and count of the events of accepted strong (off-centre) bursts


def new_state(n_tracks: int) -> np.ndarray:
    st = np.zeros((n_tracks, NSTATE), dtype=np.int64)
    st[:, S_CAND_T] = -(2**62)
    st[:, S_CAND_POL] = -1
    st[:, S_LAST_EDGE] = -(2**62)
    st[:, S_RISE] = -(2**62)
    st[:, S_GOOD] = -(2**62)
    return st


@njit(cache=True)
def _extract(x, y, t, p, keep, coarse, coarse_w, label, width, state, cx, cy, offset2, burst_us, burst_min, t_on, t_p,
             guard_us, good_us, strong_min, out_track, out_t, out_level):
    n_out = 0
    for i in range(t.size):
        if not keep[i]:
            continue
        xi = np.int64(x[i])
        yi = np.int64(y[i])
        if not coarse[(yi >> 3) * coarse_w + (xi >> 3)]:
            continue  # no track disc in this 8 x 8 block (a small table that stays in cache)
        k = label[yi * width + xi]
        if k < 0:
            continue
        ti = t[i]
        pol = 1 if p[i] > 0 else 0
        since = ti - state[k, 4]
        centred = (xi - cx[k]) ** 2 + (yi - cy[k]) ** 2 <= offset2[k]  # on the LED's own pixels
        if pol == state[k, 0] and since < t_p - guard_us:
            if since <= burst_us:
                state[k, 5] += 1  # size of the burst that made the current edge
                if centred:
                    state[k, 7] += xi
                    state[k, 8] += yi
                    state[k, 9] += 1
            continue
        if pol != state[k, 0] and since < guard_us:
            continue  # late events of the previous transition, still arriving after this edge
        if state[k, 2] != pol or ti - state[k, 1] > burst_us:
            state[k, 1] = ti
            state[k, 2] = pol
            state[k, 3] = 1
            state[k, 10] = xi
            state[k, 11] = yi
            state[k, 15] = 0
            state[k, 17] = 0
            state[k, 18] = 0
        else:
            state[k, 3] += 1
            state[k, 10] += xi
            state[k, 11] += yi
        quarter = state[k, 6] // 64  # a quarter of the mean burst size (mean kept x16)
        need = min(max(quarter, burst_min), 16)
        if pol == state[k, 0]:
            # a second burst of the current level means a missed edge only if it is a real burst,
            # not the slow decay that follows a transition
            need = max(3 * quarter, burst_min)
        n = state[k, 3]
        mid = need // 2 + 1  # the edge time is this event's: a stray event before the burst does not set it
        if n == mid:
            state[k, 14] = ti
        on_led = False
        if centred:
            state[k, 15] += 1
            state[k, 17] += xi
            state[k, 18] += yi
            if state[k, 15] == mid:
                state[k, 16] = ti
            on_led = state[k, 15] == need  # need events on the LED's own pixels: its burst
        # a strong burst (three quarters of the LED's mean burst) counts wherever it lies in the disc:
        # the LED moved
        strong = n == max(need + 1, (3 * state[k, 6]) // 64, strong_min)
        if on_led or strong:
            if on_led:
                state[k, 7] += state[k, 17]  # the accepted burst's events are the LED's own pixels
                state[k, 8] += state[k, 18]
                state[k, 9] += state[k, 15]
                edge_t = state[k, 16]
            else:
                state[k, 19] += state[k, 10]  # a strong burst: kept apart (where the LED moved to)
                state[k, 20] += state[k, 11]
                state[k, 21] += n
                edge_t = state[k, 14]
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
                if pol == 0:
                    state[k, 12] = -(2**62)  # an inserted rise makes no good pulse
            if pol == 1:
                state[k, 12] = edge_t
            elif abs(edge_t - state[k, 12] - t_on) <= good_us:
                state[k, 13] = edge_t
            out_track[n_out] = k
            out_t[n_out] = edge_t
            out_level[n_out] = pol
            n_out += 1
            if state[k, 5] > 0:  # fold the finished burst into the running mean (x16, weight 1/8)
                state[k, 6] += (16 * state[k, 5] - state[k, 6]) // 8
            state[k, 5] = state[k, 3]
            state[k, 0] = pol
            state[k, 4] = edge_t
    return n_out


def extract_edges(ev: np.ndarray, keep: np.ndarray, coarse: np.ndarray, coarse_w: int, label: np.ndarray,
                  width: int, state: np.ndarray, cx: np.ndarray, cy: np.ndarray, offset_px: np.ndarray,
                  burst_us: int, burst_min: int, t_on: int, t_p: int, guard_us: int, good_us: int,
                  strong_min: int = 8) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(track row, edge time, level) of every edge found in the kept events on labelled pixels;
    ``coarse`` marks the 8 x 8 pixel blocks (``coarse_w`` per row) that hold any labelled pixel;
    ``cx``, ``cy``, ``offset_px``: per state row, the track's centre and the radius around it of
    the LED's own pixels (px). A good pulse (its time kept in ``S_GOOD``) is a rise and a fall,
    both found from bursts, ``t_on`` ± ``good_us`` apart: the evidence that a track is a LED."""
    cap = 2 * int(keep.sum()) + 2
    out_track = np.empty(cap, dtype=np.int64)
    out_t = np.empty(cap, dtype=np.int64)
    out_level = np.empty(cap, dtype=np.int8)
    n = _extract(ev["x"], ev["y"], ev["t"], ev["p"], keep, coarse, coarse_w, label, width, state, cx, cy,
                 offset_px * offset_px, burst_us, burst_min, t_on, t_p, guard_us, good_us, strong_min, out_track,
                 out_t, out_level)
    return out_track[:n], out_t[:n], out_level[:n]
