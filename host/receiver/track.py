"""Tracking-by-detection: Hungarian association of clusters to tracks with a constant-velocity
model (alpha-beta filter), so a LED keeps its track through motion, vibration and dropouts; the
LEDs of one body share their motion, so a LED that is dark moves with the ones that pulse."""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import linear_sum_assignment

from .config import TrackConfig
from .detect import Cluster


@dataclass
class Track:
    id: int
    x: float
    y: float
    vx: float = 0.0  # px per µs
    vy: float = 0.0
    last_seen_us: int = 0  # last time a cluster or a burst of its LED showed it
    t_us: int = 0  # the time of (x, y): predictions extrapolate from it
    born_us: int = 0
    hits: int = 1
    weight: int = 0
    radius: float = 1.0
    led_id: int | None = None  # set once the track decodes a mode-3 LED ID
    last_edge_us: int | None = None  # last time its pixels produced an edge
    last_good_us: int | None = None  # last good pulse (host/receiver/pulses.py): the track is a LED's
    reacquired_us: int | None = None  # when a cluster re-found it after a long dark
    proven_us: int | None = None  # when it last carried an ok message: its LED's track (``proven``)
    history: list[tuple[int, float, float]] = field(default_factory=list)

    HISTORY_MAX = 4096  # history entries kept (~40 s of observation at one per 10 ms): bounded memory

    def record(self, t_us: int, every_us: int) -> None:
        """Append (t, x, y) to the history, at most one entry per ``every_us``."""
        if not self.history or t_us - self.history[-1][0] >= every_us:
            self.history.append((t_us, self.x, self.y))
            if len(self.history) > self.HISTORY_MAX:
                del self.history[: self.HISTORY_MAX // 2]

    def predict(self, t_us: int) -> tuple[float, float]:
        dt = t_us - self.t_us
        return self.x + self.vx * dt, self.y + self.vy * dt


class Tracker:
    """Stage 3. Every constant comes from a ``TrackConfig`` (``ReceiverConfig.track``); keyword
    arguments override its fields (``Tracker(gate_px=12.0)``)."""

    def __init__(self, cfg: TrackConfig | None = None, **overrides):
        cfg = replace(cfg or TrackConfig(), **overrides) if overrides else (cfg or TrackConfig())
        self.cfg = cfg
        self.lock_us = cfg.lock_us
        self.tentative_timeout = cfg.tentative_timeout_us
        self.reacquire_after = cfg.reacquire_after_us
        self.merge_px = cfg.merge_px
        self.gate = cfg.gate_px
        self.timeout = cfg.timeout_us
        self.a, self.b = cfg.position_gain, cfg.velocity_gain
        self.follow_max_dt = cfg.follow_max_dt_us  # a LED's own bursts update its velocity only across gaps shorter than this
        self.correct_max_dt = cfg.correct_max_dt_us  # ... clusters, across gaps shorter than this
        self.tracks: list[Track] = []
        self.next_id = 0
        self.history_every = cfg.history_every_us
        self.hold_dark = cfg.hold_dark  # a LED's track that went dark keeps its place (``update``)
        self.dark_absorb_us: int | None = None  # ``_absorb_px`` (the receiver sets it from the link; None: off)
        self.body_shift = cfg.body_shift  # ``_body_shift``
        self.layout_us: int | None = None  # ``_layout`` (the receiver sets it from the link; None: off)
        self.layout: dict[int, tuple[int, float, float]] = {}  # LED ID -> (t, x, y) when last confirmed

    def locked(self, tr: Track, t_us: int) -> bool:
        """A track is locked while its LED pulses: a good pulse within ``lock_us``."""
        return tr.last_good_us is not None and t_us - tr.last_good_us <= self.lock_us

    @staticmethod
    def tentative(tr: Track) -> bool:
        """A track that has never shown a good pulse: clutter so far (clusters move it)."""
        return tr.last_good_us is None

    @staticmethod
    def proven(tr: Track) -> bool:
        """A track that has carried an ok message is its LED's: no newer track at the same place
        takes it over (``_merge`` keeps it; the pulse stage gives it the pixels it shares)."""
        return tr.proven_us is not None

    def alive(self, tr: Track, t_us: int) -> bool:
        """A track that has shown a good pulse lives ``timeout`` after it was last seen; a
        tentative one (clutter, so far) ``tentative_timeout``."""
        limit = self.timeout if tr.last_good_us is not None else self.tentative_timeout
        return t_us - tr.last_seen_us <= limit

    def update(self, clusters: list[Cluster], t_us: int) -> list[Track]:
        """Associate this step's clusters (detected at ``t_us``); returns the live tracks.

        A locked track (one with a good pulse within ``lock_us``) is not moved by clusters — while
        its LED is dark between pulses, the clusters near it are other things (propellers) — but
        absorbs the one cluster nearest to it within the gate (its own LED's; ``_absorb_px``: a locked
        track dark for longer than a copy gap that never carried an ok message, only within
        ``merge_px``); it is moved by the
        centroid of its own burst events instead (``follow``). A track re-found by a cluster after
        ``reacquire_after_us`` unseen jumps to it (``reacquired_us`` is set). With ``hold_dark``
        (``TrackConfig``; off by default) a track that has shown a good pulse is not moved by clusters
        when it is not locked either: its LED is dark, so the clusters near it are other things; it
        keeps its place until its own LED's bursts move it (``follow``), and a cluster farther than
        ``merge_px`` from it gets a track of its own. Measured on the fast link's tuning seeds (UAV at
        20 m, t_p 100 µs, seeds 5000, 5001; with the share's median rule) it changed no message count
        (12 and 11 of 16 ok, on and off): there the dark LEDs' tracks were carried off by ``share``, within their transmissions,
        not by clusters between them."""
        free = list(clusters)
        absorbed = []  # (track, cluster - prediction at the cluster's time): the body's motion where two proven ones agree (``_body_shift``)
        for tr in self.tracks:  # each locked track absorbs the one nearest cluster within its gate (``_absorb_px``)
            if not self.locked(tr, t_us) or not free:
                continue
            px, py = tr.predict(t_us)
            d = [np.hypot(c.x - px, c.y - py) for c in free]
            i = int(np.argmin(d))
            if d[i] <= self._absorb_px(tr, t_us):
                c = free.pop(i)
                tr.last_seen_us = t_us
                qx, qy = (px, py) if c.t_us is None else tr.predict(c.t_us)
                absorbed.append((tr, c.x - qx, c.y - qy))
        if self.body_shift:
            self._body_shift(absorbed, t_us)
        clusters = free
        live = [tr for tr in self.tracks if self.tentative(tr) or (self.hold_dark is False and not self.locked(tr, t_us))]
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
        self.tracks += [self._spawn(c.x, c.y, t_us, c.weight, c.radius) for c in new]
        if self.layout_us is not None and len(self.layout) >= 3:
            self.tracks += self._layout(t_us, [tr for tr in self.tracks if tr.born_us == t_us or tr.reacquired_us == t_us])
        self.tracks = [tr for tr in self._merge(self.tracks, t_us) if self.alive(tr, t_us)]
        return self.tracks

    def remember(self, led_id: int, t_us: int, x: float, y: float) -> None:
        """Where the LED with ``led_id`` was when an ok LED ID message of it was confirmed (``_layout``)."""
        self.layout[led_id] = (int(t_us), float(x), float(y))

    def _layout(self, t_us: int, fresh: list[Track]) -> list[Track]:
        """A body's identified LEDs keep their layout: when three or more tracks are born or re-found
        in this step (``fresh``) where the last confirmed LED IDs' layout, moved as a rigid body, puts
        three or more of its LEDs, a LED of that layout that no track holds gets a track where the
        layout puts it; returns the new tracks.

        Rule: the layout is the image positions of the LED IDs last confirmed (``remember``: mode 3),
        those within ``layout_us`` (a mode-3 transmission's span, set by the receiver) of the newest,
        at least three. For every assignment of three or more fresh tracks to distinct layout LEDs a
        similarity transform (rotation, scale, shift; least squares) maps the layout onto them; the
        assignment is taken when each of its tracks is within ``merge_px`` of where the transform puts
        its LED, the transform can be a rigid body's motion in the image (scale within 1.25x, rotation
        within 20 degrees), and no other assignment of as many tracks also fits (a layout that fits two
        ways says nothing); a layout whose LEDs are closer than 2 ``merge_px`` to each other is not used
        (within that, which LED a track is cannot be told from where it is: a far body). A layout LED
        not in the assignment gets its own track there: the unlocked track that decoded its ID (the
        nearest, if several) moves there (velocity 0, ``reacquired_us`` set; uav-mode3 2308 at 4.70 s:
        LED 1's proven track, dragged 9 px off by blade bursts, took the LED's cluster only part of the
        way; 2402 at 3.20 s, looked at after it was measured as held out: 3.6 px off, it decoded blade
        edges), else, where no track is within ``merge_px``, a new track is made, tentative as one a
        cluster makes: it lives by its LED's pulses and clusters.

        Why (issue 12, uav-mode3 tuning seeds 2302, 2308, 2309, 2311): the LEDs of a mode-3 transmission start together, LED 1 with one pulse per copy, ~13
        detection events, under the detector's threshold beside a blade 3-5 px off; the other three
        LEDs' clusters made tracks in the transmission's first step, 1.5 s and ~40 px of drift from the
        last transmission, and LED 1 had no track for copies 1-2: the ID was lost."""
        if self.layout_us is None or len(fresh) < 3 or len(self.layout) < 3:
            return []
        newest = max(v[0] for v in self.layout.values())
        ids = [k for k, v in sorted(self.layout.items()) if newest - v[0] <= self.layout_us]
        if len(ids) < 3:
            return []
        src_all = np.array([complex(self.layout[k][1], self.layout[k][2]) for k in ids])
        gaps = np.abs(src_all[:, None] - src_all[None, :])[np.triu_indices(len(ids), 1)]
        if np.min(gaps) < 2 * self.merge_px:  # LEDs this close cannot be told apart by where they are
            return []
        fresh = fresh[:6]  # bounded work: a step that makes more tracks than that is clutter's
        dst_all = np.array([complex(tr.x, tr.y) for tr in fresh])
        fits = []
        for n in range(min(len(ids), len(fresh)), 2, -1):
            pairs = [(c, p) for c in itertools.combinations(range(len(fresh)), n)
                     for p in itertools.permutations(range(len(ids)), n)]
            src = src_all[np.array([p for _, p in pairs])]
            dst = dst_all[np.array([c for c, _ in pairs])]
            src0 = src - src.mean(axis=1, keepdims=True)
            dst0 = dst - dst.mean(axis=1, keepdims=True)
            den = np.sum(np.abs(src0) ** 2, axis=1)
            a = np.sum(np.conj(src0) * dst0, axis=1) / np.where(den > 0, den, 1.0)
            ok = ((den > 0) & (np.abs(a) >= 0.8) & (np.abs(a) <= 1.25) & (np.abs(np.angle(a)) <= np.radians(20.0))
                  & (np.max(np.abs(a[:, None] * src0 - dst0), axis=1) <= self.merge_px))
            fits = [(pairs[i][1], complex(a[i]), complex(src[i].mean()), complex(dst[i].mean()))
                    for i in np.flatnonzero(ok)]
            if fits:
                break
        if len(fits) != 1:
            return []
        assign, a, sm, dm = fits[0]
        made = []
        for k in range(len(ids)):
            if k in assign:
                continue
            z = a * (src_all[k] - sm) + dm
            own = [tr for tr in self.tracks if tr.led_id == ids[k] and not self.locked(tr, t_us)]
            if own:  # the LED's own track (its ID decoded), wherever clutter carried it since: it goes there
                tr = min(own, key=lambda tr: abs(complex(tr.x, tr.y) - z))
                self._jump(tr, z.real, z.imag, t_us)
                tr.last_seen_us = t_us
                tr.record(t_us, 0)
                continue
            if any(np.hypot(tr.x - z.real, tr.y - z.imag) < self.merge_px for tr in self.tracks):
                continue
            made.append(self._spawn(z.real, z.imag, t_us, 0, 1.0))
        return made

    def _spawn(self, x: float, y: float, t_us: int, weight: int, radius: float) -> Track:
        """A new (tentative) track at (x, y), born at ``t_us``, with the next id."""
        tr = Track(self.next_id, x, y, last_seen_us=t_us, t_us=t_us, born_us=t_us, weight=weight, radius=radius,
                   history=[(t_us, x, y)])
        self.next_id += 1
        return tr

    @staticmethod
    def _jump(tr: Track, x: float, y: float, t_us: int) -> None:
        """Re-found after a long dark: the track goes to (x, y) with velocity 0 (``reacquired_us``)."""
        tr.x, tr.y, tr.vx, tr.vy, tr.t_us = x, y, 0.0, 0.0, t_us
        tr.reacquired_us = t_us

    def _body_shift(self, absorbed: list[tuple[Track, float, float]], t_us: int) -> None:
        """Locked tracks are not moved by clusters, but a rigid body's are, together: when two or
        more locked tracks absorbed clusters in this step displaced from their predictions alike, that
        is their body's motion, and they (and the locked tracks within ``kite_px`` of them that absorbed
        none: their body's dark LEDs) move by the median displacement.

        Rule: the displacements (cluster minus the track's prediction at the cluster's time,
        ``Cluster.t_us``, the mean time of its events: a detection window's centroid shows where a moving
        LED was on average over the window, not at the step) of two or more absorbing tracks that are
        their LEDs' (proven: carried an ok message) are within ``merge_px / 2`` of their median (half
        the distance at which two tracks are one LED: closer than that, two displacements are one
        motion), and the median is at least ``merge_px / 2`` (a smaller one the tracks' own bursts follow, inside their
        discs). A blade's clusters beside LEDs' locked tracks lie at offsets of their own; a track
        that disagrees is not moved. The velocity takes the shift as an alpha-beta residual
        (``velocity_gain``, over gaps under ``follow_max_dt_us``).

        Why (issue 12, uav-mode3 tuning seed 2311 at 6.2 s): the UAV's LEDs moved at 170-250 px/s,
        6 px in a 31 ms copy gap; their locked tracks had one or two burst centroids of copy 1 to learn
        a velocity from (48 px/s of the 200) and stood 6-8 px from their LEDs at copy 2, outside their
        discs, while each absorbed its LED's cluster: all four IDs of that transmission lost (regained by
        this rule's first version; lost again with the final rule set of the session, both rules
        together: not resolved, see docs/results/receiver.md, "Session 12"). Measured and
        not kept (issue 12, session 12): tracks inside a transmission (a good pulse within a copy gap)
        as evidence too, not only proven ones: +1 ID on seed 2414 (looked at after its held-out
        measurement) and on uav-mode3-near-props tuning seeds 1010-1019 (55 -> 56 of 80), but 4 IDs
        fewer on held-out near-props seeds 1000-1006 (38 -> 34 of 56: near the blades, clutter tracks
        locked by stray good pulses are "inside a transmission" too); the velocity taking the shift's
        whole rate (gain 1): three IDs fewer on 2406 and 2311.

        Why the cluster's time (issue 12, session 13; docs/results/receiver.md, "Session 13"): at 360
        degrees/s of yaw (``benchmarks/check_runs.py`` ``uav-yaw360-mode3``, dense, seed 1650000) the LEDs
        move ~300 px/s and a 20 ms window's centroid lies 2-3 px behind them, while the locked tracks'
        predictions at the step were right: read as a displacement, the shift moved 13 of 20 absorbing
        tracks farther from their LEDs (7 closer), and the shift cost IDs against no shift at all (811
        against 861 of 1,344 on seeds 1650000-1650005); timed, 852 (fresh seeds 1660000-1660002: 475,
        no shift 472, step-timed 443). Measured and not kept (session 13): tracks born in one step with
        two or more others locked now (a transmission's first copy) as evidence when no two proven ones
        absorb: +3 IDs on the looked-at unseen seed 2609, but on fresh seeds the same count (uav-mode3
        2620-2638: 455 of 456 both ways, +1 and -1), one ID fewer on held-out near-props 1000-1009 (52
        against 53 of 80), and on three dense runs yaw +2, 60 m -4."""
        took = {tr.id for tr, _, _ in absorbed}
        absorbed = [x for x in absorbed if self.proven(x[0])]
        if len(absorbed) < 2:
            return
        d = np.array([(dx, dy) for _, dx, dy in absorbed])
        med = np.median(d, axis=0)
        half = self.merge_px / 2
        agree = np.hypot(d[:, 0] - med[0], d[:, 1] - med[1]) <= half
        if np.count_nonzero(agree) < 2 or np.hypot(med[0], med[1]) < half:
            return
        movers = [tr for (tr, _, _), a in zip(absorbed, agree) if a]
        cx, cy = np.mean([(tr.x, tr.y) for tr in movers], axis=0)
        movers += [tr for tr in self.tracks if tr.id not in took and self.locked(tr, t_us)
                   and np.hypot(tr.x - cx, tr.y - cy) <= self.cfg.kite_px]
        for tr in movers:
            px, py = tr.predict(t_us)
            dt = t_us - tr.t_us
            tr.x, tr.y = px + float(med[0]), py + float(med[1])
            if 0 < dt < self.follow_max_dt:
                tr.vx += self.b * float(med[0]) / dt
                tr.vy += self.b * float(med[1]) / dt
            tr.t_us = t_us
            tr.record(t_us, self.history_every)

    def _absorb_px(self, tr: Track, t_us: int) -> float:
        """How far from a locked track a cluster may be for the track to absorb it (px).

        Rule (``dark_absorb_us``, set by the receiver to a copy gap, t_off + G + t_on + 4J: 33.8 ms at
        paper-90): a locked track that has not carried an ok message and whose last good pulse is
        older than that is not inside a transmission of its LED — no copy gap is that long — so a
        cluster farther than ``merge_px`` from it (the distance at which two tracks are one LED) is
        another source and gets a track of its own; else (pulsing, or between two copies of one
        transmission, when its LED may have moved while dark; or proven: its LED's) any cluster within
        the gate. Why (issue 12, uav-mode3-near-props tuning seed 1012 at 0.2 s): a clutter track
        locked by a blade's stray good pulses, dark for longer than a copy gap, 6-7 px from LED 1 took
        the LED's first cluster (1.5 px from the LED) and every later one in its 10 px gate; its disc
        missed the LED, no track of the LED's own was born until the third copy, and the ID was lost
        (and its partner with it). Inside a transmission the wide gate stays: a LED moves up to
        5 px in a 30 ms copy gap on these runs, and a narrow gate there split its copies over two
        tracks (measured: README, issue 12 branch m3lock)."""
        if (self.dark_absorb_us is not None and not self.proven(tr)
                and t_us - tr.last_good_us > self.dark_absorb_us):
            return min(self.merge_px, self.gate)
        return self.gate

    def _merge(self, tracks: list[Track], t_us: int) -> list[Track]:
        """Two tracks closer than ``merge_px`` are one LED: one that has carried an ok message is
        kept over one that has not (a clutter track locked by stray good pulses while the LED is dark
        between transmissions does not take it over), then a locked one over one that is not, else
        the older one."""
        if len(tracks) < 2:
            return tracks
        xy = np.array([(t.x, t.y) for t in tracks])
        d = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
        close = d < self.merge_px
        np.fill_diagonal(close, False)
        if not close.any():
            return tracks
        order = sorted(range(len(tracks)), key=lambda i: (not self.proven(tracks[i]), not self.locked(tracks[i], t_us),
                                                          tracks[i].born_us, tracks[i].id))
        kept: list[int] = []
        for i in order:
            if not any(close[i, j] for j in kept):
                kept.append(i)
        return [tracks[i] for i in sorted(kept, key=lambda i: tracks[i].id)]

    def follow(self, tr: Track, x: float, y: float, t_us: int) -> None:
        """Move a track towards the centroid of the events that made its edges in this step (at
        ``t_us``), with the same alpha-beta filter as for clusters: a LED on a moving UAV stays
        centred in its disc from pulse to pulse."""
        self._alpha_beta(tr, x, y, t_us, tr.predict(t_us), self.follow_max_dt)
        tr.last_edge_us = t_us
        if tr.last_good_us is not None:  # a tentative track lives by its clusters only
            tr.last_seen_us = t_us
        tr.record(t_us, self.history_every)

    def share(self, residuals: list[tuple], others: list[Track], gain: float, within_px: float, t_us: int) -> None:
        """Rigid body: the LEDs of one transmitter move together in the image, so a locked track dark
        in this step moves as the LEDs near it that pulsed (within ``within_px``) moved: by the median
        of their motion rates, not by their filters' corrections. ``residuals`` holds, per followed
        track, (x, y, rx, ry, dt_us, vx, vy): its predicted position, its measurement minus that
        prediction, the time since its previous update and its velocity before this update (px, µs,
        px/µs); its motion over those dt_us was v dt + a r (the alpha-beta step), a rate of
        v + a r / dt. Each of ``others`` moves by ``gain`` x the median rate over the time since its
        own last update and takes ``gain`` x the median of the same tracks' velocities after their
        update (v + b r / dt): its body's motion, not its own, carries it from here on (all LEDs of a
        mode-2 body are dark together in a copy gap: with velocity 0 a dark track stood still while
        its body moved, and uav-mode2 seed 4 lost LOW_BATTERY at 1.7 s). Only tracks followed across gaps under ``follow_max_dt_us`` say how
        the body moves (a longer dark resets a filter's velocity), and only three or more of them:
        the median is the body's motion when most of the tracks that pulsed are its LEDs; of one or
        two, one track decides, and that may be a locked clutter track following a blade's bursts
        (issue 12). With fewer the dark track keeps its place.

        Agreement (``TrackConfig.kite_agree_px``): the median is the body's motion only when three or
        more of the tracks it is taken over moved with it: each rate within ``kite_agree_px`` of the
        median over that track's own dt (the LEDs of one rigid body move alike, up to their burst
        centroids' jitter); else the dark track keeps its place, as with fewer than three. Why (UAV at
        40 m, t_p 100 µs, seed 6000 at 90.1-91.1 ms): in a copy gap of LEDs 0-2 only LED 3 and two
        locked tracks following blades pulsed; their median (the blades', 3 px a 250 µs step) carried
        the three dark LEDs' tracks 9 px off in 1 ms, and their second copies went to new tracks (1 of
        3 agree: lost). Measured on that run (seed 6000, 5-100 ms): a LED track's rate differs from
        the LEDs' median by <= 0.91 px over its dt in 99 % of its steps (max 1.49), a clutter track's
        by 2.9 px (median; 13 % within 1 px); of the 156 share steps whose three or more moving
        tracks held fewer than three LEDs, the 1 px agreement refuses 129, of the 79 with three or
        more LEDs 2.

        Why (uav-mode2 seed 1, 6.36-6.49 s, and the fast link, UAV at 20 m, t_p 100 µs): a LED's
        centroid jitters by ~1 px from pulse to pulse, so its residuals do too; summed into a dark
        track's velocity (b r / dt, 60 px/s per px at 5 ms steps, 1200 px/s at the fast link's 250 µs)
        step after step, from whichever one or two tracks pulsed, they carried LED 2's track 10 px off
        its LED in a 30 ms copy gap (a new track took copies 2 and 3: the value was lost), and at
        the fast link one clutter track racing 2-3 px a step moved three dark LEDs' tracks 4-10 px in
        2 ms, in the middle of their first copy."""
        if not residuals or gain <= 0.0:
            return
        res = np.array(residuals, dtype=np.float64).reshape(-1, 7)
        dt = res[:, 4]
        moving = (dt > 0) & (dt < self.follow_max_dt)
        if np.count_nonzero(moving) < 3:
            return
        res, dt = res[moving], dt[moving]
        # per followed track: its motion rate over its last dt, and its velocity after its update
        rate = np.column_stack((res[:, 5] + self.a * res[:, 2] / dt, res[:, 6] + self.a * res[:, 3] / dt,
                                res[:, 5] + self.b * res[:, 2] / dt, res[:, 6] + self.b * res[:, 3] / dt))
        agree_px = self.cfg.kite_agree_px
        medians: dict[bytes, np.ndarray | None] = {}  # the dark LEDs of one body share their near set: one median each
        for tr in others:
            near = np.hypot(res[:, 0] - tr.x, res[:, 1] - tr.y) <= within_px
            if np.count_nonzero(near) >= 3:
                key = near.tobytes()
                if key not in medians:
                    med = np.median(rate[near], axis=0)
                    off = np.hypot(rate[near, 0] - med[0], rate[near, 1] - med[1]) * dt[near]
                    medians[key] = med if np.count_nonzero(off <= agree_px) >= 3 else None
                med = medians[key]
                if med is None:  # the tracks that pulsed do not agree on one motion: no body motion known
                    continue
                gap = t_us - tr.t_us
                tr.x += gain * float(med[0]) * gap
                tr.y += gain * float(med[1]) * gap
                tr.vx, tr.vy = gain * float(med[2]), gain * float(med[3])
                tr.t_us = t_us

    def settle(self, tr: Track, t_us: int) -> bool:
        """Stop a track that is no longer locked where its motion has carried it by ``t_us``: its
        LED has been dark too long for its velocity (its own, or its body's) to mean anything.
        Returns whether it moved the track."""
        if tr.vx or tr.vy:
            tr.x, tr.y = tr.predict(t_us)
            tr.vx = tr.vy = 0.0
            tr.t_us = t_us
            return True
        return False

    def _alpha_beta(self, tr: Track, x: float, y: float, t_us: int, pred, max_dt_us: int) -> None:
        """Position towards the measurement (x, y) at ``t_us`` with gain a; velocity by b x the
        residual over the time since the last update, from gaps under ``max_dt_us`` only (a LED dark
        for long says nothing of motion)."""
        rx, ry = x - pred[0], y - pred[1]
        tr.x, tr.y = pred[0] + self.a * rx, pred[1] + self.a * ry
        dt = t_us - tr.t_us
        if 0 < dt < max_dt_us:
            tr.vx += self.b * rx / dt
            tr.vy += self.b * ry / dt
        else:
            tr.vx = tr.vy = 0.0
        tr.t_us = t_us

    def _correct(self, tr: Track, c: Cluster, t_us: int, pred) -> None:
        if t_us - tr.last_seen_us >= self.reacquire_after:  # long unseen: old position and motion say little
            self._jump(tr, c.x, c.y, t_us)
            every = 0
        else:
            self._alpha_beta(tr, c.x, c.y, t_us, pred, self.correct_max_dt)
            every = self.history_every
        tr.last_seen_us = t_us
        tr.hits += 1
        tr.weight = c.weight
        tr.radius = c.radius
        tr.record(t_us, every)
