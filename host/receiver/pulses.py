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
the last one, so one lost burst does not merge two pulses. A burst counts only while its events
outnumber the events of the current level that came since it began: a transition changes which
polarity dominates the LED's disc (in a dark room the dim rim pixels keep decaying after a fall,
OFF events amid the next pulse's ON events, for longer than a short t_p). A burst makes one edge and is then spent
(the next burst starts afresh), and every edge of a track is later than the one before: a track's
edges strictly increase. All state is carried across calls, so chunking does not change the result.

The dark rule (dynamic timing, ``PulseParams.dark_check``; issue 12): a LED rises only where the code
puts a rise, a dark after its last fall of t_off (inside a symbol), t_off + B (between symbols), t_off + G
(between copies) ± 2J, or a transmission gap (>= t_off + G_T - 2J). The darks are counted from the LED's
own fall, one that ended a good pulse (``S_GOOD``); after any other fall (clutter's, or one inserted for
a missed burst) the place of the next rise is not known and the rule does not apply — else one stray
fall would make every weaker rise of the LED after it need a full burst. A burst of ON events at any other dark
is the LED's only when a pulse was lost before it, and then it is a full burst (three quarters of the
LED's mean, the evidence a missed edge needs); a weaker one is not an edge. What it rejects: the few ON
events a dark LED's pixels keep making between its pulses (sensor noise and leak on the lit pixels; a
blade's ON as it leaves the pixel), which had made a rise 2-7 ms after a fall — an extra pulse in the
symbol, or the LED's next rise taken as a missed fall (uav-mode2-near-props tuning seeds 1030, 1032:
copies read '...2' for '...1', LANDING for '9 6').
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from numba import njit

# state columns per track
(S_LEVEL, S_CAND_T, S_CAND_POL, S_CAND_N, S_LAST_EDGE, S_BURST_N, S_MEAN16, S_SX, S_SY, S_SN, S_CSX, S_CSY, S_RISE,
 S_GOOD, S_CAND_MID, S_CN, S_CMID, S_CCX, S_CCY, S_OSX, S_OSY, S_OSN, S_CAND_OPP) = range(23)
NSTATE = 23  # S_SX, S_SY, S_SN: sums of x, y and count of the events in accepted bursts (the LED's
# own pixels); S_CSX, S_CSY: sums of x, y of the candidate burst's events; S_RISE: the last rising
# edge found from a burst (not inserted); S_GOOD: the last fall that ended a good pulse; S_CAND_MID:
# the time of the candidate's middle event of the first ``need`` (a strong burst's edge time);
# S_CN, S_CMID, S_CCX, S_CCY: the same for its centred events (within ``offset_px`` of the centre);
# S_OSX, S_OSY, S_OSN: sums of x, y and count of the events of accepted strong (off-centre) bursts;
# S_CAND_OPP: events of the current level in the disc since the candidate burst began


BLOCK_SHIFT = 3  # the coarse table marks blocks of BLOCK_PX x BLOCK_PX pixels that hold a track's disc
BLOCK_PX = 1 << BLOCK_SHIFT

# the kernel's parameter record (``PulseParams.kernel_params``): int64, by these indices
(P_WIDTH, P_COARSE_W, P_BURST_US, P_BURST_MIN, P_STRONG_MIN, P_T_ON, P_T_P, P_GUARD_US, P_GOOD_US, P_DARK_CHECK,
 P_DARK1, P_DARK2, P_DARK3, P_DARK_T, P_J2) = range(15)
NPARAM = 15


@dataclass(frozen=True)
class PulseParams:
    """What the edge kernel needs, resolved (µs, px)."""

    width: int  # sensor width: labels are indexed y * width + x
    burst_us: int
    burst_min: int
    strong_min: int
    t_on: int
    t_p: int
    guard_us: int
    good_us: int
    # the code's darks (dynamic timing; ``dark_check``): a rise is the LED's at a dark after its last fall of
    # t_off, t_off + B or t_off + G (± j2 = 2J), or at least t_off + G_T - j2; elsewhere only from a full
    # burst (``_extract``: the dark rule). Zero / False: no such check (fixed frames, ASCII, callers of old)
    darks: tuple[int, int, int, int] = (0, 0, 0, 0)
    j2: int = 0
    dark_check: bool = False

    @classmethod
    def code_darks(cls, link) -> dict:
        """The ``darks``, ``j2`` and ``dark_check`` fields for a dynamic N-pulse ``link``."""
        J2 = 2 * link.jitter_us
        return {"darks": (int(link.t_off), int(link.t_off + link.B), int(link.t_off + link.G),
                          int(link.t_off + link.G_T)), "j2": int(J2), "dark_check": True}

    @property
    def coarse_w(self) -> int:
        """Blocks per row of the coarse table."""
        return -(-self.width // BLOCK_PX)

    def kernel_params(self) -> np.ndarray:
        prm = np.zeros(NPARAM, dtype=np.int64)
        prm[P_WIDTH], prm[P_COARSE_W] = self.width, self.coarse_w
        prm[P_BURST_US], prm[P_BURST_MIN], prm[P_STRONG_MIN] = self.burst_us, self.burst_min, self.strong_min
        prm[P_T_ON], prm[P_T_P], prm[P_GUARD_US], prm[P_GOOD_US] = self.t_on, self.t_p, self.guard_us, self.good_us
        prm[P_DARK_CHECK] = int(self.dark_check)
        prm[P_DARK1], prm[P_DARK2], prm[P_DARK3], prm[P_DARK_T] = self.darks
        prm[P_J2] = self.j2
        return prm


def new_state(n_tracks: int) -> np.ndarray:
    st = np.zeros((n_tracks, NSTATE), dtype=np.int64)
    st[:, S_CAND_T] = -(2**62)
    st[:, S_CAND_POL] = -1
    st[:, S_LAST_EDGE] = -(2**62)
    st[:, S_RISE] = -(2**62)
    st[:, S_GOOD] = -(2**62)
    return st


@njit(cache=True, nogil=True)
def _extract(ev, keep, coarse, label, state, cx, cy, offset2, prm, out_track, out_t, out_level):
    """``extract_edges``' loop over the events ``ev`` (records with fields x, y, t, p, e.g.
    ``EVENT_DTYPE``: one base pointer and fixed field offsets, not four strided columns)."""
    width, coarse_w = prm[P_WIDTH], prm[P_COARSE_W]
    burst_us, burst_min, strong_min = prm[P_BURST_US], prm[P_BURST_MIN], prm[P_STRONG_MIN]
    t_on, t_p, guard_us, good_us = prm[P_T_ON], prm[P_T_P], prm[P_GUARD_US], prm[P_GOOD_US]
    dark_check, j2 = prm[P_DARK_CHECK], prm[P_J2]
    d1, d2, d3, dt_ = prm[P_DARK1], prm[P_DARK2], prm[P_DARK3], prm[P_DARK_T]
    n_out = 0
    for i in range(ev.size):
        if not keep[i]:
            continue
        xi = np.int64(ev[i].x)
        yi = np.int64(ev[i].y)
        if not coarse[(yi >> BLOCK_SHIFT) * coarse_w + (xi >> BLOCK_SHIFT)]:
            continue  # no track disc in this block of BLOCK_PX x BLOCK_PX (a small table that stays in cache)
        k = label[yi * width + xi]
        if k < 0:
            continue
        ti = np.int64(ev[i].t)
        pol = 1 if ev[i].p > 0 else 0
        since = ti - state[k, S_LAST_EDGE]
        centred = (xi - cx[k]) ** 2 + (yi - cy[k]) ** 2 <= offset2[k]  # on the LED's own pixels
        if pol == state[k, S_LEVEL] and since < t_p - guard_us:
            state[k, S_CAND_OPP] += 1  # the current level still shows: against a candidate of the other
            if since <= burst_us:
                state[k, S_BURST_N] += 1  # size of the burst that made the current edge
                if centred:
                    state[k, S_SX] += xi
                    state[k, S_SY] += yi
                    state[k, S_SN] += 1
            continue
        if pol != state[k, S_LEVEL] and since < guard_us:
            continue  # late events of the previous transition, still arriving after this edge
        if state[k, S_CAND_POL] != pol or ti - state[k, S_CAND_T] > burst_us:
            state[k, S_CAND_T] = ti
            state[k, S_CAND_POL] = pol
            state[k, S_CAND_N] = 1
            state[k, S_CSX] = xi
            state[k, S_CSY] = yi
            state[k, S_CN] = 0
            state[k, S_CCX] = 0
            state[k, S_CCY] = 0
            state[k, S_CAND_OPP] = 0
        else:
            state[k, S_CAND_N] += 1
            state[k, S_CSX] += xi
            state[k, S_CSY] += yi
        quarter = state[k, S_MEAN16] // 64  # a quarter of the mean burst size (mean kept x16)
        need = min(max(quarter, burst_min), 16)
        if pol == state[k, S_LEVEL]:
            # a second burst of the current level means a missed edge only if it is a real burst,
            # not the slow decay that follows a transition
            need = max(3 * quarter, burst_min)
        n = state[k, S_CAND_N]
        mid = need // 2 + 1  # the edge time is this event's: a stray event before the burst does not set it
        if n == mid:
            state[k, S_CAND_MID] = ti
        on_led = False
        if centred:
            state[k, S_CN] += 1
            state[k, S_CCX] += xi
            state[k, S_CCY] += yi
            if state[k, S_CN] == mid:
                state[k, S_CMID] = ti
            on_led = state[k, S_CN] >= need  # need events on the LED's own pixels: its burst
        # a strong burst (three quarters of the LED's mean burst) counts wherever it lies in the disc:
        # the LED moved
        strong = n >= max(need + 1, (3 * state[k, S_MEAN16]) // 64, strong_min)
        # a transition changes which polarity dominates the disc: a burst counts only while its events
        # outnumber those of the current level since it began (in a dark room the dim rim pixels still
        # decay from the last fall, OFF events amid the ON ones, for longer than a short t_p)
        if (on_led or strong) and n > state[k, S_CAND_OPP]:
            if (dark_check and pol == 1 and state[k, S_LEVEL] == 0 and state[k, S_GOOD] == state[k, S_LAST_EDGE]
                    and n < max(3 * quarter, burst_min)):
                # the dark rule: a rise off the code's darks after the LED's own last fall needs a full burst
                d = (state[k, S_CMID] if on_led else state[k, S_CAND_MID]) - state[k, S_LAST_EDGE]
                if not (abs(d - d1) <= j2 or abs(d - d2) <= j2 or abs(d - d3) <= j2 or d >= dt_ - j2):
                    continue
            if on_led:
                state[k, S_SX] += state[k, S_CCX]  # the accepted burst's events are the LED's own pixels
                state[k, S_SY] += state[k, S_CCY]
                state[k, S_SN] += state[k, S_CN]
                edge_t = state[k, S_CMID]
            else:
                state[k, S_OSX] += state[k, S_CSX]  # a strong burst: kept apart (where the LED moved to)
                state[k, S_OSY] += state[k, S_CSY]
                state[k, S_OSN] += n
                edge_t = state[k, S_CAND_MID]
            level = state[k, S_LEVEL]
            # edges strictly increase: an edge comes after the last one (and leaves room for a missed
            # edge inserted between them); only events with equal times could break it
            lo = state[k, S_LAST_EDGE] + (2 if pol == level else 1)
            if edge_t < lo:
                edge_t = lo
            if pol == level:
                # the opposite edge was missed: insert it at its nominal place
                fill = state[k, S_LAST_EDGE] + t_on if pol == 1 else edge_t - t_on
                if fill <= state[k, S_LAST_EDGE]:
                    fill = state[k, S_LAST_EDGE] + 1
                if fill >= edge_t:
                    fill = edge_t - 1
                out_track[n_out] = k
                out_t[n_out] = fill
                out_level[n_out] = 1 - pol + 2  # + darkgate.INSERTED: no burst showed this edge
                n_out += 1
                if pol == 0:
                    state[k, S_RISE] = -(2**62)  # an inserted rise makes no good pulse
            if pol == 1:
                state[k, S_RISE] = edge_t
            elif abs(edge_t - state[k, S_RISE] - t_on) <= good_us:
                state[k, S_GOOD] = edge_t
            out_track[n_out] = k
            out_t[n_out] = edge_t
            out_level[n_out] = pol
            n_out += 1
            if state[k, S_BURST_N] > 0:  # fold the finished burst into the running mean (x16, weight 1/8)
                state[k, S_MEAN16] += (16 * state[k, S_BURST_N] - state[k, S_MEAN16]) // 8
            state[k, S_BURST_N] = state[k, S_CAND_N]
            state[k, S_LEVEL] = pol
            state[k, S_LAST_EDGE] = edge_t
            # the burst is spent: the next one starts afresh (a burst that began before this edge and
            # lived on, when burst_us is long against t_p, made edges before it: out of order)
            state[k, S_CAND_POL] = -1
            state[k, S_CAND_T] = -(2**62)
    return n_out


def extract_edges(ev: np.ndarray, keep: np.ndarray, coarse: np.ndarray, label: np.ndarray, state: np.ndarray,
                  cx: np.ndarray, cy: np.ndarray, offset_px: np.ndarray, prm: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(track row, edge time, level) of every edge found in the kept events on labelled pixels;
    ``coarse`` marks the blocks of ``BLOCK_PX`` x ``BLOCK_PX`` pixels (``coarse_w`` per row) that
    hold any labelled pixel; ``cx``, ``cy``, ``offset_px``: per state row, the track's centre and
    the radius around it of the LED's own pixels (px); ``prm``: ``PulseParams.kernel_params()``. A
    good pulse (its time kept in ``S_GOOD``) is a rise and a fall, both found from bursts,
    ``t_on`` ± ``good_us`` apart: the evidence that a track is a LED. Levels: 1 rise, 0 fall, plus 2
    (``darkgate.INSERTED``) for an edge inserted for a missed burst."""
    cap = 2 * int(np.count_nonzero(keep)) + 2
    out_track = np.empty(cap, dtype=np.int64)
    out_t = np.empty(cap, dtype=np.int64)
    out_level = np.empty(cap, dtype=np.int8)
    n = _extract(ev, keep, coarse, label, state, cx, cy, offset_px * offset_px, prm,
                 out_track, out_t, out_level)
    return out_track[:n], out_t[:n], out_level[:n]


@njit(cache=True, nogil=True)
def _paint_discs(cx, cy, r, rows, width, height, coarse_w, label, coarse, out_idx, out_blocks):
    """Label the pixels of disc j (centre cx[j], cy[j], radius r[j]: (x - cx)^2 + (y - cy)^2 <= r^2)
    with rows[j], in order (a later disc owns the pixels it shares with an earlier one), and mark
    their blocks in ``coarse``; the labelled pixels and blocks go to ``out_idx``, ``out_blocks``."""
    m = 0
    for j in range(cx.size):
        c_x, c_y, rr = cx[j], cy[j], r[j]
        ri = np.int64(np.ceil(rr))
        x0, y0 = np.int64(c_x) - ri, np.int64(c_y) - ri
        for ys in range(y0, np.int64(c_y) + ri + 2):
            for xs in range(x0, np.int64(c_x) + ri + 2):
                if (xs - c_x) ** 2 + (ys - c_y) ** 2 <= rr * rr and xs >= 0 and ys >= 0 and xs < width and ys < height:
                    k = ys * width + xs
                    label[k] = rows[j]
                    b = (ys >> BLOCK_SHIFT) * coarse_w + (xs >> BLOCK_SHIFT)
                    coarse[b] = True
                    out_idx[m] = k
                    out_blocks[m] = b
                    m += 1
    return m


@njit(cache=True, nogil=True)
def _disc_radii(xy, rank, oi, rad, radius_px, radius_max_px, offset_min, offset_ratio, prow, pcx, pcy, pr,
                cx, cy, offset):
    """The discs of ``_paint`` in one pass (``disc_radii_numpy`` is the rule in numpy, the same
    floats): disc j is centred on ``xy[oi[j]]``, its radius ``2 rad[j] + 1`` within
    [``radius_px``, ``radius_max_px``] and at most 0.45 x the distance to the nearest other row q
    of ``xy`` that bounds it (for a ranked disc, rank > 0: those of at least its rank; else all);
    writes the centres and radii to ``pcx``, ``pcy``, ``pr`` and, at the state row ``prow[j]``, the
    centre and the LED's own radius (``max(offset_min, offset_ratio x radius)``) to ``cx``, ``cy``,
    ``offset``; returns the pixels the discs can cover (the size of ``_paint_discs``' outputs)."""
    cap = 0
    for j in range(oi.size):
        o = oi[j]
        c_x, c_y = xy[o, 0], xy[o, 1]
        r = min(max(radius_px, 2.0 * rad[j] + 1.0), radius_max_px)
        own = rank[o]
        dmin = np.inf
        near = False
        for q in range(xy.shape[0]):
            if q == o or (own > 0 and rank[q] < own):
                continue
            near = True
            dmin = min(dmin, np.hypot(xy[q, 0] - c_x, xy[q, 1] - c_y))
        if near:
            r = min(r, 0.45 * dmin)
        pcx[j], pcy[j], pr[j] = c_x, c_y, r
        row = prow[j]
        cx[row], cy[row] = c_x, c_y
        offset[row] = max(offset_min, offset_ratio * r)
        side = 2.0 * np.ceil(r) + 2.0
        cap += np.int64(side * side)
    return cap


def disc_radii_numpy(xy, rank, oi, rad, radius_px, radius_max_px):
    """The radii of ``_disc_radii`` with numpy's whole-array operations (the reference for its floats)."""
    n = oi.size
    pcx, pcy = xy[oi, 0].copy(), xy[oi, 1].copy()
    r = np.minimum(np.maximum(radius_px, 2.0 * rad + 1.0), radius_max_px)
    own_rank = rank[oi]
    near = np.where(own_rank[:, None] > 0, rank[None, :] >= own_rank[:, None], True)
    near[np.arange(n), oi] = False
    if near.any():
        d = np.hypot(xy[None, :, 0] - pcx[:, None], xy[None, :, 1] - pcy[:, None])
        dmin = np.where(near, d, np.inf).min(axis=1)
        r = np.where(near.any(axis=1), np.minimum(r, 0.45 * dmin), r)
    return pcx, pcy, r


class PulseStage:
    """Stage 4: each live track's disc is painted into a label image, and the kernel turns the kept
    events on labelled pixels into that track's edges (``extract_edges``). A track born in this
    step first reads the earlier steps of the detection window too: the events that made it be
    detected hold its LED's first pulses. One state row per track (``rows``: track id -> row)."""

    def __init__(self, cfg, prm: PulseParams, width: int, height: int, n_hist: int):
        self.cfg, self.prm, self.width, self.height = cfg, prm, width, height
        self.kparams = prm.kernel_params()
        self.n_prev = max(1, n_hist - 1)
        self.state = new_state(64)
        # per state row: the track's centre and the radius of the LED's own pixels around it (px)
        self.cx, self.cy, self.offset = np.zeros(64), np.zeros(64), np.zeros(64)
        self.rows: dict[int, int] = {}
        self.label = np.full(width * height, -1, dtype=np.int32)
        self.coarse = np.zeros(prm.coarse_w * -(-height // BLOCK_PX), dtype=np.bool_)
        self.prev: deque = deque()  # the (events, keep) of the steps in the detection window before this one

    # -- rows --------------------------------------------------------------------------------
    def full(self) -> bool:
        return len(self.rows) >= self.state.shape[0]

    def add_row(self, tid: int) -> int:
        """A row for a new track (after ``compact`` when the table is full); grows the table when needed."""
        row = len(self.rows)
        if row >= self.state.shape[0]:
            self.state = np.vstack([self.state, new_state(self.state.shape[0])])
        self.rows[tid] = row
        return row

    def compact(self, keep: list[int]) -> None:
        """Keep the rows of the tracks ``keep`` (in that order), forget the others."""
        state = new_state(max(64, 2 * len(keep)))
        for new_row, tid in enumerate(keep):
            state[new_row] = self.state[self.rows[tid]]
        self.state = state
        self.rows = {tid: i for i, tid in enumerate(keep)}

    # -- one step ----------------------------------------------------------------------------
    def run(self, ev: np.ndarray, keep: np.ndarray, tracks: list, born: list, locked: dict, t_us: int):
        """(rows, times, levels) of the edges of ``tracks`` in this step's events (and, for the
        ``born`` ones, in the window's earlier steps); ``locked``: track id -> locked at ``t_us``."""
        parts = []
        if born and self.prev:
            painted = self._paint(born, tracks, locked, t_us)
            for pev, pkeep in self.prev:
                if pev.size:
                    parts.append(self._edges(pev, pkeep))
            self._unpaint(painted)
        painted = self._paint(tracks, tracks, locked, t_us)
        if ev.size and painted:
            parts.append(self._edges(ev, keep))
        self._unpaint(painted)
        self.prev.append((ev, keep))
        if len(self.prev) > self.n_prev:
            self.prev.popleft()
        if not parts:
            z = np.zeros(0, dtype=np.int64)
            return z, z, np.zeros(0, dtype=np.int8)
        if len(parts) == 1:
            return parts[0]
        return tuple(np.concatenate([p[i] for p in parts]) for i in range(3))

    def _edges(self, ev: np.ndarray, keep: np.ndarray):
        return extract_edges(ev, keep, self.coarse, self.label, self.state, self.cx, self.cy, self.offset,
                             self.kparams)

    def _paint(self, tracks: list, others: list, locked: dict, t_us: int) -> list:
        """Label the pixels of each track's disc with its state row; returns what to unpaint.

        The radius comes from the track's blob, capped, and is at most 0.45 x the distance to any
        other track — for a locked track, any other locked track: the clutter near a LED does not
        shrink its disc. Locked tracks are painted last, so where discs overlap they own the pixels.
        ``locked`` may give ranks instead of booleans (the receiver: 2 for a track that has carried
        an ok message, 1 locked, 0 neither): a track's disc is shrunk only by tracks of at least its
        rank (rank > 0), and higher ranks are painted later."""
        cfg, W, H = self.cfg, self.width, self.height
        painted = []
        if self.cx.size < self.state.shape[0]:
            n = self.state.shape[0]
            self.cx, self.cy, self.offset = np.resize(self.cx, n), np.resize(self.cy, n), np.resize(self.offset, n)
        xy = np.array([tr.predict(t_us) for tr in others], dtype=float).reshape(-1, 2)
        rank = np.array([int(locked[tr.id]) for tr in others], dtype=np.int64)
        index = {tr.id: i for i, tr in enumerate(others)}
        order = sorted(tracks, key=lambda tr: locked[tr.id])
        n = len(order)
        if n == 0:
            return painted
        # all discs at once, in one kernel (element by element the numpy arithmetic of ``disc_radii_numpy``)
        oi = np.array([index[tr.id] for tr in order], dtype=np.int64)
        rad = np.array([tr.radius for tr in order], dtype=float)
        prow = np.array([self.rows[tr.id] for tr in order], dtype=np.int32)
        pcx, pcy, pr = np.empty(n), np.empty(n), np.empty(n)
        cap = _disc_radii(xy, rank, oi, rad, float(cfg.radius_px), float(cfg.radius_max_px),
                          float(cfg.burst_offset_min_px), float(cfg.burst_offset_ratio), prow,
                          pcx, pcy, pr, self.cx, self.cy, self.offset)
        idx = np.empty(cap, dtype=np.int64)
        blocks = np.empty(cap, dtype=np.int64)
        m = _paint_discs(pcx, pcy, pr, prow, W, H, self.prm.coarse_w, self.label, self.coarse, idx, blocks)
        painted.append((idx[:m], blocks[:m]))
        return painted

    def _unpaint(self, painted: list) -> None:
        for idx, blocks in painted:
            self.label[idx] = -1
            self.coarse[blocks] = False
