"""``LiveBuffer``: a live source read on its own thread into a bounded buffer.

Policy when the consumer (the receiver) falls behind (decision): the buffer holds at most
``max_events`` events; when a new chunk would exceed that, the OLDEST buffered chunks are dropped
until it fits (a chunk larger than the whole buffer is kept alone). Every drop is counted
(``stats['dropped_chunks']``, ``stats['dropped_events']``) and reported by the commands; the
receiver sees a time gap there, never reordered events. Memory is bounded by ``max_events`` plus
what one read hands out (``coalesce_events``, or one chunk when that is larger).

Chunks are kept as the source delivered them and converted to the event dtype only when handed
out: a source with ``next_raw`` / ``raw_len`` / ``to_events`` (dv.py) queues its native batches,
so a dropped batch costs no conversion; any other source queues event arrays. Each read hands out
everything queued, in order, up to ``coalesce_events`` events (at least one chunk), as ONE array:
a receiver that fell behind takes its backlog in few large steps instead of one call per 1 ms
packet. Counts are per source chunk (``received_chunks``, ``dropped_chunks``); ``reads`` counts
the arrays handed out.

``stats['stream_cpu_s']``: the process's CPU seconds (all threads: reader, receiver, the rest)
from the first chunk's arrival to the end of the stream handed out, so a live run's cost per stream
second leaves out the start (imports, warm-up, connecting).

Each chunk carries its arrival time (``time.monotonic()``) for latency reports: ``last_arrival``
is the arrival of the newest chunk handed out, ``arrival_at(t_us)`` the arrival of the first chunk
of the last read whose last event is at or after ``t_us`` (the chunk that brought the stream to
``t_us``; the newest one when none).
"""

from __future__ import annotations

import threading
import time
from collections import deque

import numpy as np

from .packets import concat_events

DEFAULT_MAX_EVENTS = 4_000_000
DEFAULT_COALESCE_EVENTS = 262_144


class LiveBuffer:
    live = True

    def __init__(self, source, max_events: int = DEFAULT_MAX_EVENTS, coalesce_events: int = DEFAULT_COALESCE_EVENTS):
        if max_events <= 0:
            raise ValueError("max_events must be > 0")
        if coalesce_events <= 0:
            raise ValueError("coalesce_events must be > 0")
        self.source = source
        self.meta = source.meta
        self.max_events = int(max_events)
        self.coalesce_events = int(coalesce_events)
        raw = all(hasattr(source, a) for a in ("next_raw", "raw_len", "to_events"))
        self._len = source.raw_len if raw else len
        self._convert = source.to_events if raw else concat_events
        self._items = _raw_iter(source) if raw else source
        self.q: deque[tuple[float, object]] = deque()
        self.buffered = 0
        self.cv = threading.Condition()
        self.done = False
        self.error: BaseException | None = None
        self.last_arrival: float | None = None
        self._arrivals: list[tuple[int, float]] = []  # (last event time, arrival) per chunk of the last read
        self.stats = {"received_chunks": 0, "received_events": 0, "dropped_chunks": 0, "dropped_events": 0,
                      "max_buffered_events": 0, "max_events": self.max_events, "reads": 0, "stream_cpu_s": None}
        self._cpu0: float | None = None
        self.meta["live"] = self.stats
        self.thread = threading.Thread(target=self._pump, name="npulse-live-source", daemon=True)
        self.thread.start()

    def _pump(self) -> None:
        try:
            for chunk in self._items:
                self.put(chunk)
                if self.done:
                    break
        except BaseException as exc:  # handed to the consumer, raised there
            self.error = exc
        finally:
            with self.cv:
                self.done = True
                self.cv.notify_all()

    def put(self, chunk, arrival: float | None = None) -> None:
        """Add one chunk (the reader thread; public for tests of the policy)."""
        now = time.monotonic() if arrival is None else arrival
        n = self._len(chunk)
        if self._cpu0 is None:
            self._cpu0 = time.process_time()
        with self.cv:
            self.stats["received_chunks"] += 1
            self.stats["received_events"] += n
            while self.q and self.buffered + n > self.max_events:
                _, old = self.q.popleft()
                k = self._len(old)
                self.buffered -= k
                self.stats["dropped_chunks"] += 1
                self.stats["dropped_events"] += k
            self.q.append((now, chunk))
            self.buffered += n
            self.stats["max_buffered_events"] = max(self.stats["max_buffered_events"], self.buffered)
            self.cv.notify_all()

    def __iter__(self):
        return self

    def __next__(self) -> np.ndarray:
        with self.cv:
            while not self.q and not self.done:
                self.cv.wait()
            taken: list[tuple[float, object]] = []
            n = 0
            while self.q:
                k = self._len(self.q[0][1])
                if taken and n + k > self.coalesce_events:
                    break
                taken.append(self.q.popleft())
                n += k
            self.buffered -= n
        if taken:  # converted outside the lock: the reader goes on queueing (and dropping)
            self.stats["reads"] += 1
            chunks = [c for _, c in taken]
            ev = self._convert(chunks)
            ends = np.cumsum([self._len(c) for c in chunks]) - 1
            t_last = ev["t"][ends]
            self._arrivals = [(int(t), a) for t, (a, _) in zip(t_last, taken)]
            self.last_arrival = taken[-1][0]
            return ev
        if self.error is not None:
            err, self.error = self.error, None
            raise err
        if self._cpu0 is not None and self.stats["stream_cpu_s"] is None:
            self.stats["stream_cpu_s"] = round(time.process_time() - self._cpu0, 3)
        raise StopIteration

    def arrival_at(self, t_us: int) -> float | None:
        """Arrival of the first chunk of the last read whose last event is at or after ``t_us``
        (the newest chunk's when none is)."""
        for t_last, arrival in self._arrivals:
            if t_last >= t_us:
                return arrival
        return self.last_arrival

    def close(self) -> None:
        with self.cv:
            self.done = True
            self.cv.notify_all()
        self.source.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _raw_iter(source):
    """The source's native chunks (``next_raw``) until it ends."""
    while True:
        try:
            yield source.next_raw()
        except StopIteration:
            return
