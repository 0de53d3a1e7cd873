"""The streaming receiver, a pipeline of stages run once per step of ``config.step_us`` of event time:

    filter (filters.FilterStage) -> detect (detect.DetectStage) -> track (track.Tracker)
      -> pulses (pulses.PulseStage) -> decode (stream_decode.StreamDecoder per track) -> vote (vote.VoteStage)

Step k holds the events with k * step <= t < (k + 1) * step and is processed as soon as an event at
or after its end arrives (or at ``flush``). So feeding all events at once or in any chunks gives the
same messages. Time follows events: an idle stretch is jumped over to the next deadline a timeout
sets or the next event's step (``_skip_idle``). Events older than the step being processed are
late: counted (``stats['late_events']``), reported as a warning, and dropped. Buffered events out
of time order are sorted (counted, warned).
"""

from __future__ import annotations

import math
import time
import weakref
from bisect import bisect_left, bisect_right
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace

import numpy as np

from npulse.host.events.dtype import EVENT_DTYPE, concat_events
from npulse.protocol.codebook import Codebook
from npulse.protocol import auth as _auth
from npulse.protocol.decoder import DecodedCopy, DecodedMessage
from npulse.protocol.errors import NpulseError

from .chunktimes import chunk_view, first_at
from .config import ReceiverConfig
from .darkgate import INSERTED, DarkGate
from .detect import DetectorError, DetectStage
from .filters import FilterStage
from .ledids import LedIdStage
from .message import Message
from .pulses import S_GOOD, S_OSN, S_OSX, S_OSY, S_SN, S_SX, S_SY, PulseParams, PulseStage
from .stream_decode import StreamDecoder
from .track import Track, Tracker
from .vote import VoteStage

STAGES = ("filter", "detect", "track", "pulses", "decode", "vote")
# the pulse state's burst sums that _move_tracks zeroes once a track followed them: two runs of columns
_SUMS, _OSUMS = slice(S_SX, S_SN + 1), slice(S_OSX, S_OSN + 1)
if (S_SY, S_SN, S_OSY, S_OSN) != (S_SX + 1, S_SX + 2, S_OSX + 1, S_OSX + 2):
    raise ImportError("pulses' burst sums are no longer adjacent columns: receiver._SUMS must change")


class ReceiverError(NpulseError):
    pass


class Receiver:
    """The streaming ground-station decoder: events in, decoded messages out.

    ``Receiver(codebook, config).feed(events)`` takes event chunks in time order and returns the
    messages completed by them; ``flush()`` ends the stream and returns the rest. Every stage runs
    on a fixed grid of event time (``config.step_us``), so chunked and whole feeding give identical
    messages. ``events``: npulse's ``EVENT_DTYPE`` (x, y, t int64 µs, p) or any structured array
    ``as_events`` converts (fields in any order, e.g. Metavision's (x, y, p, t) or tonic's
    (t, x, y, p); aliases ``ts``/``timestamp``, ``polarity``). Bad input is counted, not raised
    (``stats``: out of view, late, unsorted) and each kind gives one line in ``warnings``. Every
    decoded copy is reported; a message that is not certain has ``status`` other than ``"ok"``.

    ``workers``: threads that share the work; the messages do not depend on it. With 2 or more, the
    filter runs on a thread of its own, up to ``AHEAD_STEPS`` steps with events ahead of the step
    going through detect ... vote (``_filter_ahead``: the filter needs only its events and the pixel
    state its previous step left; it runs the steps in stream order); with 3 or more, that filter
    also cuts the sensor into ``workers - 1`` bands of pixel rows filtered at once
    (``filters.filter_events``). ``decode_chunks(chunks)`` (``npulse decode`` and ``npulse bench``
    with ``--workers``) also reads the chunks on a thread and takes each in while the steps before
    it run, so the filter thread goes on across chunk boundaries. ``close()`` (or dropping the
    receiver) ends the threads.
    """

    SKIP_IDLE = True  # jump over idle stretches (``_skip_idle``); False: run every step (the reference)
    # workers > 1: steps with events the filter thread may be ahead of the step being run (a queue: the
    # filter and detect ... vote each run at their own pace, a step's slow stage evens out over several)
    AHEAD_STEPS = 8
    # ``decode_chunks``: a chunk read is taken in early only while less than this many steps of stream
    # are buffered from the step being run (more than the filter's lead, so it never runs dry)
    TAKE_AHEAD_STEPS = 2 * AHEAD_STEPS
    # ``decode_chunks``: the reading thread's nice value above the receiver's (``ReadAhead``): on 2 cores
    # it reads when the filter or detect ... vote wait (bench-dense, --workers 2: 1.6 -> 1.7x; docs/results/
    # measured.md, issue 17's branch workers2 row: reader nice 0 36-43 Mev/s, nice 5 / 10 / 19 ~45)
    READER_NICE = 10

    def __init__(self, codebook: Codebook, config: ReceiverConfig | None = None, key: bytes | None = None,
                 workers: int = 1):
        """``key``: the 32-byte key of a codebook with ``link.auth`` (SPEC.md 1, Authentication);
        without it such a codebook's messages are ``unauthenticated``, never ok. ``workers``: threads
        (see ``--workers``); the messages do not depend on it."""
        cfg = (config or ReceiverConfig()).resolved(codebook.link)  # the times that follow the link
        if cfg.step_us <= 0 or cfg.detect_window_us < cfg.step_us:
            raise ReceiverError("step_us must be > 0 and detect_window_us >= step_us")
        if not isinstance(workers, int) or workers < 1:
            raise ReceiverError(f"workers must be an integer >= 1, not {workers!r}")
        self.workers = workers
        self._pool = self._band_pool = None  # the filter-ahead thread; the other bands' threads
        self._ahead: deque = deque()  # (step, future of the filter's result) of the steps filtered ahead, in order
        self._complete_until = -math.inf  # stream time up to which buffered steps run in this call
        if workers > 1:
            self._pool = ThreadPoolExecutor(1, thread_name_prefix="npulse-receiver-filter")
            self._close = weakref.finalize(self, self._pool.shutdown, wait=False)
        if workers > 2:
            self._band_pool = ThreadPoolExecutor(workers - 2, thread_name_prefix="npulse-receiver-band")
            self._close_bands = weakref.finalize(self, self._band_pool.shutdown, wait=False)
        res = cfg.resolve(codebook.link)
        self.res = res
        # the config as run: the link's times and the high-pass bounds resolved (reported in summaries)
        self.cfg = cfg = replace(cfg, highpass_us=res.highpass_us, highpass_min_us=res.highpass_min_us)
        self.cb = replace(codebook, link=res.link)
        self.n_hist = res.n_hist
        self.guard_us, self.good_us = res.guard_us, res.good_us
        W, H = cfg.width, cfg.height
        try:
            self.detect = DetectStage(cfg.detect, W, H, res.n_hist)
        except DetectorError as exc:
            raise ReceiverError(str(exc)) from None
        L = res.link  # swept pixels (host/receiver/sweeps.py): their events make no edges
        # repeats only where the bright level lasts t_on (sweeps.py: not the ASCII baseline's long levels);
        # the rule runs in the filter's pass, on the filter's pixel rows (one cache miss per event)
        sweep = ((res.highpass_min_us, int(L.t_off + (L.G + L.G_T) / 2), cfg.sweep_repeats and cfg.scheme != "ascii",
                  cfg.sweep_spread_us) if cfg.sweep_rule else None)
        self.filter = FilterStage(cfg.filter, W, H, max(1, workers - 1), self._band_pool, sweep)
        self.sweeps = self.filter.sweep  # a sweeps.SweepMask (None: no sweep rule)
        self.tracker = Tracker(cfg.track)
        # a dark locked clutter track does not swallow a LED beside it (track.py ``Tracker._absorb_px``)
        self.tracker.dark_absorb_us = self._copy_gap_window(res.link, cfg.scheme) if cfg.dark_absorb else None
        pc = cfg.pulses
        # the dark rule (pulses.py): a rise off the code's darks needs a full burst — dynamic timing only
        # (fixed frames and ASCII bits put rises at any multiple of t_p)
        darks = PulseParams.code_darks(res.link) if cfg.rise_darks and cfg.scheme == "dynamic" else {}
        self.pulses = PulseStage(pc, PulseParams(W, pc.burst_us, pc.burst_min, pc.burst_strong_min, res.link.t_on,
                                                 res.link.t_p, res.guard_us, res.good_us, **darks), W, H, res.n_hist)
        self._within_tx = self._pulsing_window(res.link, cfg.scheme)  # _move_tracks
        # host/receiver/darkgate.py: its evidence (a good pulse lasts t_on) holds where every pulse lasts
        # t_on (dynamic, fixed); an ASCII frame's ON runs last 1..8 t_p, no t_on pulse opens the gate
        self.gate = DarkGate(res.link.t_on, res.good_us) if cfg.dark_gate and cfg.scheme != "ascii" else None
        self.decoders: dict[int, StreamDecoder] = {}
        self.track_obj: dict[int, Track] = {}  # the track of every decoder, also after the track ended
        self.vote = VoteStage(self.cb, res.hold_us, motion=self._displacement, min_agree=cfg.min_agree)
        # mode 3: an LED ID is ok only beside another LED's ID of the same transmission (ledids.py)
        self.ledids = LedIdStage(self.cb, cfg.scheme, margin_us=res.hold_us + cfg.step_us)
        # a body's identified LEDs keep their layout (track.py ``Tracker._layout``): one transmission's span
        self.tracker.layout_us = self.ledids.span if cfg.body_layout and self.ledids.on else None
        self.chunks: deque[tuple[np.ndarray, np.ndarray]] = deque()  # buffered (events, their t: chunktimes.chunk_view)
        self.step = None  # index of the next step to process
        self.stats = {"events": 0, "late_events": 0, "unsorted_chunks": 0, "out_of_view": 0, "steps": 0,
                      "steps_run": 0, "kept_raw": 0, "kept_detect": 0, "clusters_over_P": 0, "hot_pixels": 0,
                      "messages": 0, "dark_edges_dropped": 0, "gap_pulses_dropped": 0,
                      "glued_pulses_dropped": 0}
        self.auth = self.replay = None
        if codebook.link.auth is not None:  # tags checked per copy, replays per receiver run
            self.auth = _auth.Verifier(key, codebook.fingerprint)  # self.cb's link is the receiver's
            self.replay = _auth.ReplayGuard.for_codebook(self.cb)
            self.stats.update(unauthenticated=0, replayed=0)
        self.warnings: list[str] = []
        self._warned: set[str] = set()
        self._quiet = 0  # empty steps processed in a row
        self._moved = False  # the last step moved a track outside tracking (settle): run the next one
        self.stage_s: dict[str, float] | None = None  # per-stage wall time (s) when profiling (``profile()``)

    @property
    def hot(self):
        return self.filter.hot

    @property
    def pixels(self):
        return self.filter.pixels

    def close(self) -> None:
        """End the worker threads (``workers`` > 1); the receiver then runs on one thread."""
        while self._ahead:
            self._ahead.popleft()[1].result()  # (none is pending between feed calls)
        if self._pool is not None:
            self._close()
            self._pool = None
        if self._band_pool is not None:
            self._close_bands()
            self._band_pool = self.filter.pool = None
            self.filter.workers = 1

    def profile(self) -> None:
        """Record the wall time of each stage from now on (``stage_s``; ``npulse bench --stages``)."""
        self.stage_s = {s: 0.0 for s in STAGES}

    # -- public API ------------------------------------------------------------------------
    def feed(self, events: np.ndarray) -> list[Message]:
        """Add events (EVENT_DTYPE, or a structured array ``as_events`` converts); returns the
        messages completed by them. ReceiverError when the array cannot be converted."""
        if events.dtype != EVENT_DTYPE:
            from npulse.host.events.dtype import ConversionError, as_events

            try:
                events = as_events(np.asarray(events))
            except ConversionError as exc:
                raise ReceiverError(f"events must have npulse's event dtype or fields x, y, t, p: {exc} "
                                    f"(dtype {events.dtype})") from None
        if events.size == 0:
            return []
        self.stats["events"] += int(events.size)
        t, in_order = chunk_view(events)  # the times (a view, for the step cuts) and their order, in one pass
        if not in_order:
            self.stats["unsorted_chunks"] += 1
            self._warn("unsorted", "events out of time order were sorted (within what was buffered)")
            order = np.argsort(t, kind="stable")
            events, t = events[order], t[order]
        if self.step is None:
            self.step = int(t[0]) // self.cfg.step_us
        start = self.step * self.cfg.step_us
        if t[0] < start:
            n_late = first_at(t, start)
            self.stats["late_events"] += n_late
            self._warn("late", "events older than the step being processed were dropped (late events)")
            events, t = events[n_late:], t[n_late:]
            if events.size == 0:
                return []
        if self.chunks and t[0] < self.chunks[-1][1][-1]:
            merged = concat_events([c for c, _ in self.chunks] + [events])
            order = np.argsort(merged["t"], kind="stable")
            merged = merged[order]
            self.chunks = deque([(merged, np.ascontiguousarray(merged["t"]))])
            self.stats["unsorted_chunks"] += 1
            self._warn("unsorted", "events out of time order were sorted (within what was buffered)")
        else:
            self.chunks.append((events, t))
        last = int(self.chunks[-1][1][-1])
        self._complete_until = last  # the steps that end by this run in this call (the filter may go ahead to them)
        out: list[Message] = []
        while self._step_ready():
            out += self._run_step()
        self._own_tail()
        return out

    TAIL_COPY_FRACTION = 4  # a buffered tail this many times smaller than the array it is a view of is copied

    def _own_tail(self) -> None:
        """The events left buffered after a feed call (the step not yet complete) as an array of
        their own when they are a small view of a larger array (a reader's chunk buffer): the view
        would keep that whole buffer alive until the next call's steps run, so the reader could not
        reuse it (one more ~13 MB chunk buffer per stream, two with ``workers`` > 1's read-ahead).
        Changes no event: the same records, copied."""
        if len(self.chunks) != 1:
            return
        ev, _ = self.chunks[0]
        base = ev.base
        if base is None or not isinstance(base, np.ndarray) or ev.nbytes * self.TAIL_COPY_FRACTION > base.nbytes:
            return
        own = ev.copy()
        t, _ = chunk_view(own)
        self.chunks[0] = (own, t)

    def decode_chunks(self, chunks, ahead: int = 1):
        """The messages of ``chunks`` (an iterable of event arrays, e.g. an event stream) fed in order,
        then of ``flush()``: what ``feed`` of each chunk and ``flush`` give, in the same order (so the
        same messages, stats and warnings). With ``workers`` > 1 the chunks are read on a thread
        (``events.readahead.ReadAhead``, at most ``ahead`` chunks read or being read ahead), and a
        chunk read while the steps of the ones before still run is taken in at once when it simply
        goes on from them (npulse's dtype, in time order, none before the last buffered event: what
        ``feed`` would do then is append it), so the filter thread goes on into its steps while
        detect ... vote finish the steps before it; any other chunk is fed (``feed``) once the steps
        before it have run, as one call would. ``read_wait_s``: wall time spent waiting for a chunk."""
        self.read_wait_s = 0.0
        if self._pool is None:
            for c in chunks:
                yield from self.feed(c)
                c = None
            yield from self.flush()
            return
        from npulse.host.events.readahead import EMPTY, ReadAhead

        ra = ReadAhead(chunks, ahead, nice=self.READER_NICE)
        S = self.cfg.step_us
        try:
            while True:
                complete = (self.step is not None and bool(self.chunks)
                            and (self.step + 1) * S <= self._complete_until)
                try:
                    if complete and self._complete_until - self.step * S >= self.TAKE_AHEAD_STEPS * S:
                        c = EMPTY  # enough buffered beyond the step: memory stays bounded, the reader waits
                    elif complete:
                        c = ra.get(block=False)
                    else:
                        a = time.perf_counter()
                        c = ra.get()
                        self.read_wait_s += time.perf_counter() - a
                except Exception:  # reading failed: first the steps the chunks before it complete, as with feed
                    while self._step_ready():
                        yield from self._run_step()
                    raise
                if c is ra.END:
                    break
                if c is not EMPTY:
                    if not self._append_early(c):
                        while self._step_ready():  # the steps a feed call of the chunks so far runs
                            yield from self._run_step()
                        yield from self.feed(c)
                    c = None
                    continue
                if self._step_ready():
                    yield from self._run_step()
            while self._step_ready():
                yield from self._run_step()
            self._own_tail()
        finally:
            ra.close()
        yield from self.flush()

    def _step_ready(self) -> bool:
        """Whether a feed call's loop would run a step now (``feed``; after an idle jump, False when
        the step jumped to is not complete)."""
        S = self.cfg.step_us
        if self.step is None or (self.step + 1) * S > self._complete_until:
            return False
        return not (self._skip_idle() and (self.step + 1) * S > self._complete_until)

    def _append_early(self, events) -> bool:
        """Append a chunk that simply goes on from what is buffered (npulse's dtype, at least one
        event, in time order, none before the last buffered event, after the first step): ``feed``
        would only append it and count its events. False: nothing done (``feed`` it)."""
        if (self.step is None or not self.chunks or not isinstance(events, np.ndarray) or events.dtype != EVENT_DTYPE
                or events.size == 0):
            return False
        t, in_order = chunk_view(events)
        if not in_order or t[0] < self.chunks[-1][1][-1]:
            return False
        self.stats["events"] += int(events.size)
        self.chunks.append((events, t))
        self._complete_until = int(t[-1])
        return True

    def flush(self) -> list[Message]:
        """Process what is buffered and decode everything still open."""
        out: list[Message] = []
        if self.step is None:
            return out
        self._complete_until = math.inf
        while self.chunks:
            self._skip_idle()
            out += self._run_step()
        now = self.step * self.cfg.step_us
        for tid, dec in self.decoders.items():
            had, had_g = dec.gap_pulses_dropped, dec.glued_pulses_dropped
            out += self._emit(tid, dec.poll(now, final=True), now)
            self.stats["gap_pulses_dropped"] += dec.gap_pulses_dropped - had
            self.stats["glued_pulses_dropped"] += dec.glued_pulses_dropped - had_g  # transmissions.glued_pulses
        out += self._confirmed(self.ledids.run(now, final=True), now)
        out += self._count(self.vote.run(now, final=True))
        return out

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
            if dec.n and dec.n % 2 == 0:
                cand += [end_reaches(dec.last + dec.thr_msg), end_reaches(dec.last + dec.thr_tx)]
        cand += [end_reaches(t) for t in self.vote.deadlines()]
        cand += [end_reaches(t) for t in self.ledids.deadlines()]
        future = [c for c in cand if c >= self.step]
        return min(future) if future else 2**62

    # -- one step ----------------------------------------------------------------------------
    def _take_step_events(self) -> np.ndarray:
        """The buffered events of the current step (views where they lie in one chunk)."""
        end = (self.step + 1) * self.cfg.step_us
        parts = []
        while self.chunks:
            ev, t = self.chunks[0]
            i = first_at(t, end)
            if i == t.size:
                parts.append(ev)
                self.chunks.popleft()
                continue
            parts.append(ev[:i])
            self.chunks[0] = (ev[i:], t[i:])
            break
        if not parts:
            return np.zeros(0, dtype=EVENT_DTYPE)
        return parts[0] if len(parts) == 1 else concat_events(parts)

    def _peek_step_events(self, k: int) -> np.ndarray:
        """The buffered events of step ``k`` (``k`` not before the step to run), left there: what
        ``_take_step_events`` gives when step ``k`` runs (the buffer holds no event before the step
        to run)."""
        lo, hi = k * self.cfg.step_us, (k + 1) * self.cfg.step_us
        parts = []
        for ev, t in self.chunks:
            if t[-1] < lo:
                continue
            a = first_at(t, lo) if t[0] < lo else 0
            b = first_at(t, hi)
            if b > a:
                parts.append(ev[a:b])
            if b < t.size:
                break
        if not parts:
            return np.zeros(0, dtype=EVENT_DTYPE)
        return parts[0] if len(parts) == 1 else concat_events(parts)

    def _next_event_step(self, after: int) -> int | None:
        """The step of the first buffered event at or after ``after`` (µs); None: there is none."""
        for _, t in self.chunks:
            if t[-1] < after:
                continue
            return int(t[first_at(t, after) if t[0] < after else 0]) // self.cfg.step_us
        return None

    def _filter(self, ev: np.ndarray, k: int):
        """The filter stage of step ``k`` (and the sweep rule): (keep_raw, det, outside, hot pixels
        masked so far, keep_edges)."""
        keep_raw, det, outside, keep_edges = self.filter.run(ev, k, k * self.cfg.step_us)
        return keep_raw, det, outside, self.filter.hot.masked_total, keep_edges

    def _filter_ahead(self) -> None:
        """Queue the filter of the next steps with events on the filter thread (``workers`` > 1), up
        to ``AHEAD_STEPS`` queued, each when all its events are buffered and it runs in this call
        (so none is pending between calls, and no later chunk can change a queued step's events).
        The filter thread runs them in stream order. The filter's result depends on its events and
        the pixel state only; the empty steps between them are not filtered (their hot-pixel census
        has no new counts: the one at the next step filtered gives the same mask)."""
        if self._pool is None or not self.chunks:
            return
        S = self.cfg.step_us
        while len(self._ahead) < self.AHEAD_STEPS:
            after = (self._ahead[-1][0] + 1) * S if self._ahead else self.step * S
            k = self._next_event_step(after)
            if k is None or (k + 1) * S > self._complete_until:
                return
            self._ahead.append((k, self._pool.submit(self._filter, self._peek_step_events(k), k)))

    def _run_step(self, final: bool = False) -> list[Message]:
        cfg, prof = self.cfg, self.stage_s
        self._filter_ahead()  # this step's filter too, when the queue is empty (the filter thread runs on)
        ev = self._take_step_events()
        end = (self.step + 1) * cfg.step_us
        mid = end - cfg.step_us // 2
        k = self.step
        self.step += 1
        self.stats["steps"] += 1
        self.stats["steps_run"] += 1
        self._quiet = self._quiet + 1 if ev.size == 0 else 0
        if prof is not None:
            t0 = time.perf_counter()
        # filter (gone ahead on the filter thread when workers > 1)
        if not self._ahead:
            keep_raw, det, outside, hot, keep_edges = self._filter(ev, k)
        elif self._ahead[0][0] == k:
            keep_raw, det, outside, hot, keep_edges = self._ahead.popleft()[1].result()
        else:  # an empty step before the ones filtered ahead
            if ev.size:
                raise ReceiverError(f"step {k} has events but the filter went ahead to step {self._ahead[0][0]}")
            keep_raw, det, outside, hot = np.zeros(0, dtype=bool), ev, 0, self.stats["hot_pixels"]
            keep_edges = keep_raw
        self._filter_ahead()
        self.stats["hot_pixels"] = hot
        if outside:
            self.stats["out_of_view"] += outside
            self._warn("view", f"events outside the {cfg.width}x{cfg.height} sensor were ignored")
        self.stats["kept_raw"] += int(np.count_nonzero(keep_raw))
        self.stats["kept_detect"] += int(det.size)
        if prof is not None:
            t1 = time.perf_counter()
            prof["filter"] += t1 - t0
        # detect
        clusters, over = self.detect.run(det)
        if over:
            self.stats["clusters_over_P"] += 1
            self._warn("clusters", f"more LED candidates than P = {cfg.leds}; all are tracked, noise decodes "
                                   "as invalid")
        if prof is not None:
            t2 = time.perf_counter()
            prof["detect"] += t2 - t1
        # track
        tracks = self.tracker.update(clusters, mid)
        # a new track's edges reach back over the detection window's earlier steps (PulseStage):
        # its observation began at the first of them (bounded gaps, stream_decode)
        observed_from = end - cfg.step_us * (1 + len(self.pulses.prev))
        for tr in tracks:  # rows first: making one may compact the table, which renumbers rows
            self._row(tr.id, observed_from)
            self.track_obj[tr.id] = tr
        if prof is not None:
            t3 = time.perf_counter()
            prof["track"] += t3 - t2
        # pulses
        if self.gate is not None:
            for tr in tracks:
                dec = self.decoders.get(tr.id)
                if self.gate.step(tr.id, self.tracker.locked(tr, mid)) and dec is not None and dec.take_back_rise():
                    self.gate.dropped += 1  # half a pulse: its fall is behind the closed gate
                    self.stats["dark_edges_dropped"] = self.gate.dropped
        # the pulse stage's ranks: a track that has carried an ok message, then a locked one (_paint)
        locked = {tr.id: 2 if self.tracker.proven(tr) else int(self.tracker.locked(tr, mid)) for tr in tracks}
        born = [tr for tr in tracks if tr.born_us == mid or tr.reacquired_us == mid]
        rows, times, levels = self.pulses.run(ev, keep_edges, tracks, born, locked, mid)
        if prof is not None:
            t4 = time.perf_counter()
            prof["pulses"] += t4 - t3
        self._move_tracks(tracks, mid)  # the track stage's second half: LEDs followed by their own bursts
        if prof is not None:
            t5 = time.perf_counter()
            prof["track"] += t5 - t4
        # decode
        out = self._decode(rows, times, levels, end)
        if prof is not None:
            t6 = time.perf_counter()
            prof["decode"] += t6 - t5
        out += self._confirmed(self.ledids.run(end, final=False), end)
        # vote
        out += self._count(self.vote.run(end, final=False))
        if prof is not None:
            prof["vote"] += time.perf_counter() - t6
        return out

    def _row(self, tid: int, observed_from: int | None = None) -> int:
        row = self.pulses.rows.get(tid)
        if row is None:
            if self.pulses.full():
                self._compact()
            row = self.pulses.add_row(tid)
            self.decoders[tid] = StreamDecoder(self.cb, self.cfg.scheme, self.auth, start_us=observed_from)
        return row

    def _compact(self) -> None:
        """Forget state of tracks that no longer exist (bounded memory on long streams)."""
        live = {tr.id for tr in self.tracker.tracks}
        keep = [tid for tid in self.pulses.rows if tid in live or self.decoders[tid].pending]
        self.pulses.compact(keep)
        self.decoders = {tid: self.decoders[tid] for tid in keep}
        self.track_obj = {tid: t for tid, t in self.track_obj.items() if tid in self.decoders}
        if self.gate is not None:
            self.gate.forget(set(keep))

    def _move_tracks(self, tracks: list[Track], mid: int) -> None:
        """A locked track follows the centroid of its own burst events (its LED's pixels, else the
        strong bursts where the LED moved to); one dark in this step moves with the LEDs of its body
        that pulsed (``Tracker.share``); one no longer locked settles where its motion carried it."""
        cfg, state, rows = self.cfg, self.pulses.state, self.pulses.rows
        residuals, still = [], []
        moved = False
        # the tracks' state rows read at once as Python ints (one gather, not a numpy scalar per read)
        trows = [rows[tr.id] for tr in tracks]
        for tr, row, vals in zip(tracks, trows, state[trows].tolist() if trows else []):
            good, sx, sy, sn = vals[S_GOOD], vals[S_SX], vals[S_SY], vals[S_SN]
            osx, osy, osn = vals[S_OSX], vals[S_OSY], vals[S_OSN]
            if good > -(2**61):
                tr.last_good_us = good
            locked = self.tracker.locked(tr, mid)
            n = sn + osn
            if n >= 3:
                px, py = tr.predict(mid)
                # the LED's own pixels: a measure of the body's motion — only from a track whose LED is
                # pulsing now (a good pulse within ``_pulsing_window``), not one locked by a stray good
                # pulse of clutter or one whose LED is dark in a copy gap (issue 12: blade-following
                # tracks dragged LEDs)
                if locked and sn >= 3 and mid - tr.last_good_us <= self._within_tx:
                    residuals.append((px, py, sx / sn - px, sy / sn - py, mid - tr.t_us, tr.vx, tr.vy))
                self.tracker.follow(tr, (sx + osx) / n, (sy + osy) / n, mid)
                st = state[row]
                st[_SUMS] = 0  # S_SX, S_SY, S_SN
                st[_OSUMS] = 0  # S_OSX, S_OSY, S_OSN
            elif locked:
                still.append(tr)
            elif tr.last_good_us is not None:
                moved |= self.tracker.settle(tr, mid)
        self.tracker.share(residuals, still, cfg.kite_gain, cfg.kite_px, mid)
        self._moved = moved

    @staticmethod
    def _pulsing_window(link, scheme: str) -> int:
        """How recent a track's last good pulse must be for its burst centroid to count as a measure
        of its body's motion (``Tracker.share``), µs.

        Rule (dynamic timing): the longest dark inside a copy is the symbol gap, t_off + B (+ 2J), so a
        LED that is sending a copy shows a good pulse (recorded at its fall) at least every
        t_off + B + t_on + 4J (13.8 ms at paper-90, the receiver's J 450 µs). A track whose last good
        pulse is older is not pulsing now: its LED is dark in a copy or transmission gap, and the events
        that make bursts on its pixels are clutter's (a blade, the frame's edge), or it is a clutter track locked by
        one stray good pulse and since following a blade. Its centroid says nothing of the body.
        Why not the transmission's span (t_off + G + 2J, the rule before): in a mode-1 copy gap every
        LED of the body is dark, so every track within that window that made bursts was clutter,
        and the median of three such tracks (blade followers 50-80 px from the LEDs) carried the dark
        LEDs' tracks 4-11 px off in one gap (uav-mode1-near-props tuning seed 1020 at 0.62 and 1.80 s):
        the first pulses of the next copy fell outside the disc, or a new track took the copy.
        Fixed frames and the ASCII baseline hold longer darks inside a copy (empty slots, runs of
        zero bits): they keep the transmission's span."""
        J = link.jitter_us
        if scheme == "dynamic":
            return int(link.t_off + link.B + link.t_on + 4 * J)
        return int(link.t_off + link.G + 2 * J)

    @staticmethod
    def _copy_gap_window(link, scheme: str) -> int | None:
        """The longest a LED inside a transmission is dark, plus one pulse: a copy gap, t_off + G + 2J
        (the message-gap band's upper edge), and a pulse t_on + 2J after it (33.8 ms at paper-90, J
        450 µs), µs. A track dark longer is between transmissions (``Tracker._absorb_px``). Dynamic
        timing only (None: off): fixed frames and ASCII hold longer darks inside a copy."""
        if scheme != "dynamic":
            return None
        return int(link.t_off + link.G + link.t_on + 4 * link.jitter_us)

    def _decode(self, rows: np.ndarray, times: np.ndarray, levels: np.ndarray, end: int) -> list[Message]:
        """Each track's new edges to its decoder; what every decoder completes by ``end``."""
        if rows.size:
            row_to_tid = {row: tid for tid, row in self.pulses.rows.items()}
            order = rows.argsort(kind="stable")
            r_sorted, t_sorted, l_sorted = rows[order], times[order], levels[order]
            bounds = (np.flatnonzero(r_sorted[1:] != r_sorted[:-1]) + 1).tolist()
            starts = [0] + bounds
            for a, b in zip(starts, bounds + [r_sorted.size]):
                tid = row_to_tid[int(r_sorted[a])]
                t_e, l_e = t_sorted[a:b], l_sorted[a:b]
                t_all, ins_all = t_e, (l_e & INSERTED) != 0
                if self.gate is not None:
                    t_e, l_e = self.gate.admit(tid, t_e, l_e)
                    self.stats["dark_edges_dropped"] = self.gate.dropped
                else:
                    l_e = l_e & 1
                self.decoders[tid].add(t_e, l_e, _inserted(t_all, ins_all, t_e))
        out: list[Message] = []
        for tid, dec in list(self.decoders.items()):
            if dec.n:
                had, had_g = dec.gap_pulses_dropped, dec.glued_pulses_dropped
                out += self._emit(tid, dec.poll(end), end)
                self.stats["gap_pulses_dropped"] += dec.gap_pulses_dropped - had  # transmissions.gap_pulses
                self.stats["glued_pulses_dropped"] += dec.glued_pulses_dropped - had_g  # transmissions.glued_pulses
        return out

    # -- output ------------------------------------------------------------------------------
    def _emit(self, tid: int, decoded: list[tuple[DecodedMessage, list[DecodedCopy]]], now: int) -> list[Message]:
        out = []
        if not decoded:
            return out
        track = next((t for t in self.tracker.tracks if t.id == tid), None)
        need = min(self.cfg.min_agree, self.cb.link.redundancy)
        for m, copies in decoded:
            status, reason = m.status, m.reason
            support = [c for c in copies if self._carries(c, m.symbols)
                       and (c.status == "ok" or self.cb.link.check_modulus is None)]  # checked: passed copies only
            agree = max(m.agree, len(support))
            last = (support or copies)[-1].start_us if copies else m.start_us
            pos, pos_us = self._position(tid, last)
            if status == "ok" and agree < need:
                # one lone copy is weak evidence (a single stray pulse reads as LED_1): not "ok"
                # on its own, though it still takes part in the vote across LEDs (mode 1)
                status, reason = "incomplete", f"only {agree} of {self.cb.link.redundancy} copies agree"
            if self.replay is not None:
                if status == "ok" and m.counter is not None:
                    why = self.replay.check(m.counter, m.start_us, tuple(m.symbols))
                    if why:
                        status, reason = _auth.REPLAYED, why
                        m = replace(m, status=status, reason=why)
                if status in (_auth.UNAUTHENTICATED, _auth.REPLAYED):
                    self.stats[status] += 1
            msg = Message(now, m.start_us, m.end_us, tid, (tid,), track.led_id if track else None, m.symbols,
                          m.content, status, m.copies, m.agree, tuple(c.symbols for c in copies),
                          tuple(c.start_us for c in copies), pos, "led", reason, pos_us, replace(m, leds=(tid,)),
                          drone=m.drone)
            if self.ledids.wants(msg):  # held until another LED of its transmission confirms it (ledids.py)
                c = (support or copies)[0]
                self.ledids.offer(msg, (c.start_us, c.end_us))
                continue
            if status == "ok" and track is not None:
                track.proven_us = now  # its LED's track: not taken over (Tracker.proven)
                if m.content.kind == "led_id":
                    track.led_id = m.content.led_id
                    msg = replace(msg, led_id=track.led_id)
            out.append(msg)
            self.vote.offer(msg)
        self.stats["messages"] += len(out)
        return out

    def _confirmed(self, msgs: list[Message], now: int) -> list[Message]:
        """The LED ID messages the mode-3 stage releases; a confirmed one marks its track as its
        LED's (``proven``, ``led_id``), as an ok message does when emitted."""
        out = []
        for msg in msgs:
            track = self.track_obj.get(msg.track)
            if msg.status == "ok" and track is not None:
                track.proven_us = now
                track.led_id = msg.content.led_id
                msg = replace(msg, led_id=track.led_id)
                at = self._first_position(track, msg.start_us)
                if at is not None:  # the body's layout (Tracker._layout): every LED where its first copy began
                    self.tracker.remember(track.led_id, *at)
            out.append(msg)
        return self._count(out)

    def _count(self, msgs: list[Message]) -> list[Message]:
        self.stats["messages"] += len(msgs)
        return msgs

    @staticmethod
    def _carries(copy: DecodedCopy, symbols: tuple) -> bool:
        """A copy carries ``symbols`` when equal to them or — for a message of 3 or more symbols —
        when it begins with them (the copy ran on into stray pulses after the message), and its
        timing vouches for each of them (``DecodedCopy.vouched``: a copy that gained or lost a pulse
        is no evidence for the symbols beside its fault; SPEC.md Sect. 5)."""
        n = len(symbols)
        got = tuple(copy.symbols)
        if not (got == symbols or (n >= 3 and got[:n] == symbols)):
            return False
        return all(copy.vouched()[:n])

    def _displacement(self, tid: int, t0: int, t1: int) -> tuple[float, float] | None:
        """How far track ``tid`` moved from ``t0`` to ``t1`` (px, from its history; None: unknown),
        the rigid-motion cue of the body grouping (bodies.py)."""
        (p0, u0), (p1, u1) = self._position(tid, t0), self._position(tid, t1)
        if p0 is None or p1 is None or u1 <= u0:
            return None
        return p1[0] - p0[0], p1[1] - p0[1]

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

    @staticmethod
    def _first_position(tr: Track, t_us: int) -> tuple[int, float, float] | None:
        """The first (t, x, y) of the track's history at or after ``t_us`` (None: none): in mode 3 every
        LED's first copy starts at the transmission's start, so these are one moment's layout."""
        i = bisect_left(tr.history, t_us, key=lambda h: h[0])
        return tr.history[i] if i < len(tr.history) else None

    def _warn(self, key: str, text: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.warnings.append(text)


def _inserted(t_all: np.ndarray, ins_all: np.ndarray, t_e: np.ndarray) -> np.ndarray:
    """Per edge of ``t_e`` (a subset of one track's edges ``t_all``, which strictly increase, after the dark
    gate): whether the pulse stage inserted it (``ins_all``); an edge not in ``t_all`` (the gate's good
    pulse rise from an earlier step) was found from a burst."""
    if not t_e.size:
        return np.zeros(0, dtype=bool)
    j = np.minimum(np.searchsorted(t_all, t_e), max(t_all.size - 1, 0))
    if not t_all.size:
        return np.zeros(t_e.size, dtype=bool)
    return (t_all[j] == t_e) & ins_all[j]
