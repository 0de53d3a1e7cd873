"""The streaming receiver: filter -> detect -> track -> extract edges -> decode -> messages.

Every stage runs once per step of ``config.step_us`` of event time: step k holds the events with
k * step <= t < (k + 1) * step and is processed as soon as an event at or after its end arrives
(or at ``flush``). So feeding all events at once or in any chunks gives the same messages.
Events older than the step being processed are late: counted (``stats['late_events']``), reported
as a warning, and dropped. Buffered events out of time order are sorted (counted, warned).
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections import deque
from dataclasses import dataclass, field, replace

import numpy as np

from npulse.host.events.dtype import EVENT_DTYPE
from npulse.protocol.codebook import Codebook
from npulse.protocol.decoder import DecodedCopy, DecodedMessage, vote_across_leds
from npulse.protocol.errors import NpulseError
from npulse.protocol.messages import Content

from .config import ReceiverConfig
from .detect import Cluster, detect_dbscan, detect_grid, led_sized
from .filters import HotPixelCensus, PixelState, filter_events
from .pulses import S_GOOD, S_OSN, S_OSX, S_OSY, S_SN, S_SX, S_SY, extract_edges, new_state
from .stream_decode import StreamDecoder
from .track import Track, Tracker


DETECTORS = ("grid", "dbscan", "pointnet")


class ReceiverError(NpulseError):
    pass


@dataclass
class Message:
    """One decoded message of one track (``kind='led'``), or a mode-1 vote across tracks (``'voted'``)."""

    t_us: int  # stream time at which the receiver emitted it
    start_us: int
    end_us: int
    track: int | None
    tracks: tuple[int, ...]
    led_id: int | None
    symbols: tuple[str | None, ...]
    content: Content
    status: str
    copies: int
    agree: int
    copy_symbols: tuple[tuple[str | None, ...], ...] = ()
    copy_starts: tuple[int, ...] = ()
    position: tuple[float, float] | None = None  # the track's image position (px) at ``position_us``:
    # the start of the last copy that carries the message (the track's history entry at or before it)
    kind: str = "led"
    reason: str | None = None
    position_us: int | None = None

    def to_dict(self) -> dict:
        c = self.content
        d = {"t_us": self.t_us, "start_us": self.start_us, "end_us": self.end_us, "kind": self.kind,
             "track": self.track, "tracks": list(self.tracks), "led_id": self.led_id, "status": self.status,
             "symbols": list(self.symbols), "copies": self.copies, "agree": self.agree,
             "content": {k: v for k, v in vars(c).items() if v is not None}, "text": c.describe()}
        if self.position is not None:
            d["position"] = [round(self.position[0], 2), round(self.position[1], 2)]
            d["position_us"] = self.position_us
        if self.reason:
            d["reason"] = self.reason
        return d


class Receiver:
    SKIP_IDLE = True  # jump over idle stretches (``_skip_idle``); False: run every step (the reference)

    def __init__(self, codebook: Codebook, config: ReceiverConfig | None = None):
        cfg = config or ReceiverConfig()
        if cfg.detector not in DETECTORS:
            raise ReceiverError(f"unknown detector {cfg.detector!r} ({', '.join(DETECTORS)})")
        self.learned = None
        if cfg.detector == "pointnet":
            try:
                from npulse.host.learn.detector import PointNetDetector
            except ImportError as exc:
                raise ReceiverError(f"the pointnet detector is not available: {exc}") from None
            self.learned = PointNetDetector.load(cfg.detector_weights)
        self.det_window: deque[np.ndarray] = deque()
        # the (events, keep) of the steps in the detection window before the current one
        self.prev: deque[tuple[np.ndarray, np.ndarray]] = deque()
        if cfg.step_us <= 0 or cfg.detect_window_us < cfg.step_us:
            raise ReceiverError("step_us must be > 0 and detect_window_us >= step_us")
        self.cfg = cfg
        link = codebook.link
        if cfg.jitter_tolerance is not None:
            link = replace(link, jitter_tolerance=cfg.jitter_tolerance)
        self.cb = replace(codebook, link=link)
        if cfg.highpass_us is None:
            shortest = link.t_p if cfg.scheme == "ascii" else min(link.t_on, link.t_off)
            cfg = replace(cfg, highpass_us=int(1.5 * shortest))
            self.cfg = cfg
        if cfg.highpass_min_us is None:
            cfg = replace(cfg, highpass_min_us=int(0.5 * min(link.t_on, link.t_off)))
            self.cfg = cfg
        self.guard_us = cfg.guard_us if cfg.guard_us is not None else int(0.3 * min(link.t_on, link.t_off))
        self.pixels = PixelState(cfg.width, cfg.height)
        self.hot = HotPixelCensus(self.pixels, cfg.hot_pixel_period_us, cfg.hot_pixel_ratio, cfg.hot_pixel_min)
        self.tracker = Tracker(cfg.gate_px, cfg.track_timeout_us, cfg.position_gain, cfg.velocity_gain,
                               lock_us=cfg.lock_us, tentative_timeout_us=cfg.tentative_timeout_us)
        self.good_us = int(cfg.good_pulse_tolerance * link.t_on)
        self.hist_steps: deque[np.ndarray] = deque()
        self.hist_sum = None
        self.n_hist = max(1, cfg.detect_window_us // cfg.step_us)
        self.pulse_state = new_state(64)
        # per state row: the track's centre and the radius of the LED's own pixels around it (px)
        self.cx, self.cy, self.offset = np.zeros(64), np.zeros(64), np.zeros(64)
        self.track_row: dict[int, int] = {}
        self.decoders: dict[int, StreamDecoder] = {}
        self.track_obj: dict[int, Track] = {}  # the track of every decoder, also after the track ended
        self.label = np.full(cfg.width * cfg.height, -1, dtype=np.int32)
        self.coarse_w = -(-cfg.width // 8)
        self.coarse = np.zeros(self.coarse_w * -(-cfg.height // 8), dtype=np.bool_)
        self.chunks: deque[tuple[np.ndarray, np.ndarray]] = deque()  # buffered (events, contiguous t)
        self.step = None  # index of the next step to process
        self.voting: list[Message] = []
        self.stats = {"events": 0, "late_events": 0, "unsorted_chunks": 0, "out_of_view": 0, "steps": 0,
                      "steps_run": 0, "kept_raw": 0, "kept_detect": 0, "clusters_over_P": 0, "hot_pixels": 0, "messages": 0}
        self.warnings: list[str] = []
        self._warned: set[str] = set()
        self._quiet = 0  # empty steps processed in a row
        self._moved = False  # the last step moved a track outside tracking (settle): run the next one

    # -- public API ------------------------------------------------------------------------
    def feed(self, events: np.ndarray) -> list[Message]:
        """Add events (EVENT_DTYPE); returns the messages completed by them."""
        if events.dtype != EVENT_DTYPE:
            raise ReceiverError(f"events must have npulse's event dtype, got {events.dtype}")
        if events.size == 0:
            return []
        self.stats["events"] += int(events.size)
        t = np.ascontiguousarray(events["t"])
        if events.size > 1 and np.any(t[1:] < t[:-1]):
            self.stats["unsorted_chunks"] += 1
            self._warn("unsorted", "events out of time order were sorted (within what was buffered)")
            order = np.argsort(t, kind="stable")
            events, t = events[order], t[order]
        if self.step is None:
            self.step = int(t[0]) // self.cfg.step_us
        start = self.step * self.cfg.step_us
        if t[0] < start:
            n_late = int(np.searchsorted(t, start, side="left"))
            self.stats["late_events"] += n_late
            self._warn("late", "events older than the step being processed were dropped (late events)")
            events, t = events[n_late:], t[n_late:]
            if events.size == 0:
                return []
        if self.chunks and t[0] < self.chunks[-1][1][-1]:
            merged = np.concatenate([c for c, _ in self.chunks] + [events])
            order = np.argsort(merged["t"], kind="stable")
            merged = merged[order]
            self.chunks = deque([(merged, np.ascontiguousarray(merged["t"]))])
            self.stats["unsorted_chunks"] += 1
            self._warn("unsorted", "events out of time order were sorted (within what was buffered)")
        else:
            self.chunks.append((events, t))
        last = int(self.chunks[-1][1][-1])
        out: list[Message] = []
        while (self.step + 1) * self.cfg.step_us <= last:
            if self._skip_idle() and (self.step + 1) * self.cfg.step_us > last:
                break
            out += self._run_step(final=False)
        return out

    def flush(self) -> list[Message]:
        """Process what is buffered and decode everything still open."""
        out: list[Message] = []
        if self.step is None:
            return out
        while self.chunks:
            self._skip_idle()
            out += self._run_step(final=False)
        now = (self.step) * self.cfg.step_us
        for tid, dec in self.decoders.items():
            out += self._emit(tid, dec.poll(now, final=True), now)
        out += self._vote(now, final=True)
        return out

    # -- one step ----------------------------------------------------------------------------
    def _take_step_events(self) -> np.ndarray:
        """The buffered events of the current step (views where they lie in one chunk)."""
        end = (self.step + 1) * self.cfg.step_us
        parts = []
        while self.chunks:
            ev, t = self.chunks[0]
            i = int(np.searchsorted(t, end, side="left"))
            if i == t.size:
                parts.append(ev)
                self.chunks.popleft()
                continue
            parts.append(ev[:i])
            self.chunks[0] = (ev[i:], t[i:])
            break
        if not parts:
            return np.zeros(0, dtype=EVENT_DTYPE)
        return parts[0] if len(parts) == 1 else np.concatenate(parts)

    # -- time follows events -----------------------------------------------------------------
    def _skip_idle(self) -> bool:
        """Jump over empty steps in which nothing can change; returns whether it jumped.

        An empty step changes nothing once the detection window holds no events (``n_hist`` empty
        steps in a row), except at the deadlines that the timeouts set: a track ends (``alive``), a
        track's lock expires (it then settles), a decoder's dark reaches the copy or transmission
        gap threshold, a vote group is held long enough. The receiver goes straight to the first of
        those, or to the step of the next buffered event, whichever is sooner: an hour of silence
        costs a handful of steps, not 720,000. The hot-pixel census of the periods skipped runs at
        the step jumped to (counts do not change while no events come). Skipped steps count in
        ``stats['steps']`` (the grid steps covered); ``stats['steps_run']`` counts those processed."""
        if not self.SKIP_IDLE or self._quiet < self.n_hist or self._moved or not self.chunks:
            return False
        S = self.cfg.step_us
        k_event = int(self.chunks[0][1][0]) // S
        if k_event <= self.step:
            return False
        target = min(k_event, self._wake_step())
        if target <= self.step:
            return False
        self.stats["steps"] += target - self.step
        self.step = target
        return True

    def _wake_step(self) -> int:
        """The first step (>= ``self.step``) at which an empty step could change the state."""
        S, h = self.cfg.step_us, self.cfg.step_us // 2
        cand = []

        def after_mid(y):  # first step whose middle (end - S/2) is later than y
            return (int(y) + h) // S

        def end_reaches(x):  # first step whose end is at or after x
            return math.ceil(x / S) - 1

        tk = self.tracker
        for tr in tk.tracks:
            limit = tk.timeout if tr.last_good_us is not None else tk.tentative_timeout
            cand.append(after_mid(tr.last_seen_us + limit))
            if tr.last_good_us is not None:
                cand.append(after_mid(tr.last_good_us + tk.lock_us))
        for dec in self.decoders.values():
            if dec.times and len(dec.times) % 2 == 0:
                cand += [end_reaches(dec.times[-1] + dec.thr_msg), end_reaches(dec.times[-1] + dec.thr_tx)]
        hold = 2 * S
        cand += [end_reaches(m.t_us + hold) for m in self.voting]
        future = [c for c in cand if c >= self.step]
        return min(future) if future else 2**62

    def _run_step(self, final: bool) -> list[Message]:
        cfg = self.cfg
        ev = self._take_step_events()
        end = (self.step + 1) * cfg.step_us
        k = self.step
        self.step += 1
        self.stats["steps"] += 1
        self.stats["steps_run"] += 1
        self._quiet = self._quiet + 1 if ev.size == 0 else 0
        self.hot.tick(end - cfg.step_us)
        self.stats["hot_pixels"] = self.hot.masked_total
        keep_raw, keep_det, outside = filter_events(ev, self.pixels, cfg, self.hot)
        if outside:
            self.stats["out_of_view"] += outside
            self._warn("view", f"events outside the {cfg.width}x{cfg.height} sensor were ignored")
        det = ev[keep_det]
        if cfg.beta > 1.0 and det.size:
            rng = np.random.default_rng([cfg.seed, k])
            det = det[rng.random(det.size) < 1.0 / cfg.beta]
        self.stats["kept_raw"] += int(keep_raw.sum())
        self.stats["kept_detect"] += int(det.size)
        clusters = self._detect(det)
        tracks = self.tracker.update(clusters, end - cfg.step_us // 2)
        out = self._extract(ev, keep_raw, tracks, end)
        out += self._vote(end, final=False)
        return out

    def _detect(self, det: np.ndarray) -> list[Cluster]:
        """Sparse sliding histogram over the last ``detect_window_us``: per step only the touched
        cells are added (and subtracted when the step leaves the window)."""
        cfg = self.cfg
        if self.hist_sum is None:
            w, h = -(-cfg.width // cfg.bin_px), -(-cfg.height // cfg.bin_px)
            self.hist_sum = np.zeros((h, w), dtype=np.int32)
        flat = self.hist_sum.reshape(-1)
        w = self.hist_sum.shape[1]
        k = (det["y"].astype(np.int64) // cfg.bin_px) * w + det["x"].astype(np.int64) // cfg.bin_px
        cells, counts = np.unique(k, return_counts=True)
        flat[cells] += counts.astype(np.int32)
        self.hist_steps.append((cells, counts))
        if len(self.hist_steps) > self.n_hist:
            old_cells, old_counts = self.hist_steps.popleft()
            flat[old_cells] -= old_counts.astype(np.int32)
        live = np.unique(np.concatenate([c for c, _ in self.hist_steps]))
        if live.size == 0:
            return []
        if self.learned is not None:
            self.det_window.append(det)
            if len(self.det_window) > self.n_hist:
                self.det_window.popleft()
            win = np.concatenate(self.det_window)
            clusters = self.learned.detect(win["x"], win["y"], win["t"], cfg.width, cfg.height)
        elif cfg.detector == "grid":
            clusters = detect_grid(self.hist_sum, cfg.bin_px, cfg.tau, cfg.min_cluster_events, cells=live)
        else:
            clusters = detect_dbscan(self.hist_sum, cfg.bin_px, cfg.tau, cfg.min_cluster_events,
                                     cfg.dbscan_eps_px, cfg.dbscan_min_samples, cells=live)
        if len(clusters) > cfg.leds:
            self.stats["clusters_over_P"] += 1
            self._warn("clusters", f"more LED candidates than P = {cfg.leds}; all are tracked, noise decodes "
                                   "as invalid")
        clusters = led_sized(clusters, cfg.max_cluster_radius_px)
        clusters.sort(key=lambda c: -c.weight)
        return clusters[: cfg.max_clusters]

    def _row(self, tid: int) -> int:
        row = self.track_row.get(tid)
        if row is None:
            row = len(self.track_row)
            if row >= self.pulse_state.shape[0]:
                self._compact()
                row = len(self.track_row)
                if row >= self.pulse_state.shape[0]:
                    self.pulse_state = np.vstack([self.pulse_state, new_state(self.pulse_state.shape[0])])
            self.track_row[tid] = row
            self.decoders[tid] = StreamDecoder(self.cb, self.cfg.scheme)
        return row

    def _compact(self) -> None:
        """Forget state of tracks that no longer exist (bounded memory on long streams)."""
        live = {tr.id for tr in self.tracker.tracks}
        keep = [(tid, row) for tid, row in self.track_row.items() if tid in live or self.decoders[tid].times]
        state = new_state(max(64, 2 * len(keep)))
        for new_row, (tid, row) in enumerate(keep):
            state[new_row] = self.pulse_state[row]
        self.pulse_state = state
        self.track_row = {tid: i for i, (tid, _) in enumerate(keep)}
        self.decoders = {tid: self.decoders[tid] for tid, _ in keep}
        self.track_obj = {tid: t for tid, t in self.track_obj.items() if tid in self.decoders}

    def _paint(self, tracks: list[Track], others: list[Track], t_us: int) -> list:
        """Label the pixels of each track's disc with its state row; returns what to unpaint.

        The radius comes from the track's blob, capped, and is at most 0.45 x the distance to any
        other track — for a locked track, any other locked track: the clutter near a LED does not
        shrink its disc. Locked tracks are painted last, so where discs overlap they own the pixels."""
        cfg = self.cfg
        painted = []
        if self.cx.size < self.pulse_state.shape[0]:
            n = self.pulse_state.shape[0]
            self.cx, self.cy, self.offset = np.resize(self.cx, n), np.resize(self.cy, n), np.resize(self.offset, n)
        locked = {tr.id: self.tracker.locked(tr, t_us) for tr in others}
        xy = np.array([tr.predict(t_us) for tr in others]).reshape(-1, 2)
        lock_mask = np.array([locked[tr.id] for tr in others], dtype=bool)
        index = {tr.id: i for i, tr in enumerate(others)}
        for tr in sorted(tracks, key=lambda tr: locked[tr.id]):
            i = index[tr.id]
            cx, cy = xy[i]
            r = min(max(cfg.radius_px, 2.0 * tr.radius + 1.0), cfg.radius_max_px)
            near = lock_mask.copy() if locked[tr.id] else np.ones(len(others), dtype=bool)
            near[i] = False
            if near.any():
                r = min(r, 0.45 * float(np.min(np.hypot(xy[near, 0] - cx, xy[near, 1] - cy))))
            row = self.track_row[tr.id]
            self.cx[row], self.cy[row] = cx, cy
            self.offset[row] = max(cfg.burst_offset_min_px, cfg.burst_offset_ratio * r)
            ri = int(np.ceil(r))
            ys, xs = np.mgrid[int(cy) - ri:int(cy) + ri + 2, int(cx) - ri:int(cx) + ri + 2]
            inside = ((xs - cx) ** 2 + (ys - cy) ** 2 <= r * r) & (xs >= 0) & (ys >= 0) & (xs < cfg.width) & (
                ys < cfg.height)
            idx = (ys[inside] * cfg.width + xs[inside]).astype(np.int64)
            self.label[idx] = row
            blocks = (ys[inside] >> 3) * self.coarse_w + (xs[inside] >> 3)
            self.coarse[blocks] = True
            painted.append((idx, blocks))
        return painted

    def _unpaint(self, painted: list) -> None:
        for idx, blocks in painted:
            self.label[idx] = -1
            self.coarse[blocks] = False

    def _edges(self, ev: np.ndarray, keep: np.ndarray):
        cfg = self.cfg
        return extract_edges(ev, keep, self.coarse, self.coarse_w, self.label, cfg.width, self.pulse_state,
                             self.cx, self.cy, self.offset, cfg.burst_us, cfg.burst_min, self.cb.link.t_on,
                             self.cb.link.t_p, self.guard_us, self.good_us, cfg.burst_strong_min)

    def _extract(self, ev: np.ndarray, keep: np.ndarray, tracks: list[Track], end: int) -> list[Message]:
        """Edges of every track from this step's events. A track born in this step first reads the
        earlier steps of the detection window too: the events that made it be detected hold its
        LED's first pulses."""
        cfg = self.cfg
        mid = end - cfg.step_us // 2
        for tr in tracks:  # rows first: making one may compact the table, which renumbers rows
            self._row(tr.id)
            self.track_obj[tr.id] = tr
        parts = []
        born = [tr for tr in tracks if tr.born_us == mid or tr.reacquired_us == mid]
        if born and self.prev:
            painted = self._paint(born, tracks, mid)
            for pev, pkeep in self.prev:
                if pev.size:
                    parts.append(self._edges(pev, pkeep))
            self._unpaint(painted)
        painted = self._paint(tracks, tracks, mid)
        if ev.size and painted:
            parts.append(self._edges(ev, keep))
        self._unpaint(painted)
        self.prev.append((ev, keep))
        if len(self.prev) > max(1, self.n_hist - 1):
            self.prev.popleft()
        if parts:
            tr_idx = np.concatenate([p[0] for p in parts])
            t_edge = np.concatenate([p[1] for p in parts])
        else:
            tr_idx = np.zeros(0, dtype=np.int64)
            t_edge = tr_idx
        residuals, still = [], []
        moved = False
        for tr in tracks:
            st = self.pulse_state[self.track_row[tr.id]]
            if st[S_GOOD] > -(2**61):
                tr.last_good_us = int(st[S_GOOD])
            locked = self.tracker.locked(tr, mid)
            n = st[S_SN] + st[S_OSN]
            if n >= 3:
                px, py = tr.predict(mid)
                if locked and st[S_SN] >= 3:  # the LED's own pixels: a measure of the body's motion
                    residuals.append((px, py, st[S_SX] / st[S_SN] - px, st[S_SY] / st[S_SN] - py, mid - tr.t_us))
                self.tracker.follow(tr, (st[S_SX] + st[S_OSX]) / n, (st[S_SY] + st[S_OSY]) / n, mid)
                st[S_SX] = st[S_SY] = st[S_SN] = st[S_OSX] = st[S_OSY] = st[S_OSN] = 0
            elif locked:
                still.append(tr)
            elif tr.last_good_us is not None:
                moved |= self.tracker.settle(tr, mid)
        self.tracker.share(residuals, still, cfg.kite_gain, cfg.kite_px, mid)
        self._moved = moved
        row_to_tid = {row: tid for tid, row in self.track_row.items()}
        if tr_idx.size:
            order = np.argsort(tr_idx, kind="stable")
            tr_sorted, t_sorted = tr_idx[order], t_edge[order]
            bounds = np.flatnonzero(np.diff(tr_sorted)) + 1
            for a, b in zip(np.concatenate(([0], bounds)), np.concatenate((bounds, [tr_sorted.size]))):
                self.decoders[row_to_tid[int(tr_sorted[a])]].add(t_sorted[a:b])
        out: list[Message] = []
        for tid, dec in list(self.decoders.items()):
            out += self._emit(tid, dec.poll(end), end)
        return out

    # -- output ------------------------------------------------------------------------------
    def _emit(self, tid: int, decoded: list[tuple[DecodedMessage, list[DecodedCopy]]], now: int) -> list[Message]:
        out = []
        track = next((t for t in self.tracker.tracks if t.id == tid), None)
        need = min(self.cfg.min_agree, self.cb.link.redundancy)
        for m, copies in decoded:
            status, reason = m.status, m.reason
            support = [c for c in copies if self._carries(c, m.symbols)]
            agree = max(m.agree, len(support))
            last = (support or copies)[-1].start_us if copies else m.start_us
            pos, pos_us = self._position(tid, last)
            if status == "ok" and agree < need:
                # one lone copy is weak evidence (a single stray pulse reads as LED_1): not "ok"
                # on its own, though it still takes part in the vote across LEDs (mode 1)
                status, reason = "incomplete", f"only {agree} of {self.cb.link.redundancy} copies agree"
            if status == "ok" and m.content.kind == "led_id" and track is not None:
                track.led_id = m.content.led_id
            msg = Message(now, m.start_us, m.end_us, tid, (tid,), track.led_id if track else None, m.symbols,
                          m.content, status, m.copies, m.agree, tuple(c.symbols for c in copies),
                          tuple(c.start_us for c in copies), pos, "led", reason, pos_us)
            out.append(msg)
            if m.content.kind in ("value1", "predefined", "text") and m.status == "ok":
                self.voting.append(replace(msg, status="ok"))
        self.stats["messages"] += len(out)
        return out

    @staticmethod
    def _carries(copy: DecodedCopy, symbols: tuple) -> bool:
        """A copy carries ``symbols`` when equal to them or — for a message of 3 or more symbols —
        when it begins with them (the copy ran on into stray pulses after the message)."""
        n = len(symbols)
        return tuple(copy.symbols) == symbols or (n >= 3 and tuple(copy.symbols[:n]) == symbols)

    def _position(self, tid: int, t_us: int) -> tuple[tuple[float, float] | None, int | None]:
        """Where track ``tid`` was at ``t_us`` (the start of a copy: its LED was transmitting then),
        from the track's history; also for a track that has since ended."""
        tr = self.track_obj.get(tid)
        if tr is None:
            return None, None
        if not tr.history:
            return (tr.x, tr.y), tr.t_us
        i = bisect_right(tr.history, t_us, key=lambda h: h[0]) - 1
        t, x, y = tr.history[max(i, 0)]
        return (x, y), t

    def _vote(self, now: int, final: bool) -> list[Message]:
        """Mode 1: messages of different tracks that overlap in time are voted into one record, once
        no track can still add to the group (two steps after its last member ended)."""
        if not self.voting:
            return []
        hold = 2 * self.cfg.step_us
        ready_before = now - hold if not final else None
        self.voting.sort(key=lambda m: m.start_us)
        groups: list[list[Message]] = []
        for m in self.voting:
            if groups and m.start_us <= max(g.end_us for g in groups[-1]):
                groups[-1].append(m)
            else:
                groups.append([m])
        out, keep = [], []
        for g in groups:
            done = final or max(m.t_us for m in g) <= ready_before
            if not done:
                keep += g
                continue
            tracks = tuple(sorted({m.track for m in g}))
            if len(tracks) < 2:
                continue
            kinds = {m.content.kind for m in g}
            if kinds != {"value1"} and len({m.symbols for m in g}) != 1:
                continue  # different offline messages per LED: mode 2, not a mode-1 broadcast
            decoded = [DecodedMessage((m.track,), m.start_us, m.end_us, m.symbols, m.content, m.status, m.copies,
                                      m.agree) for m in g]
            v = vote_across_leds(self.cb, decoded)[0]
            out.append(Message(now, v.start_us, v.end_us, None, tracks, None, v.symbols, v.content, v.status,
                               v.copies, v.agree, (), (), None, "voted", v.reason))
        self.voting = keep
        self.stats["messages"] += len(out)
        return out

    def _warn(self, key: str, text: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.warnings.append(text)
