"""``LiveBuffer``: a live source read on its own thread into a bounded buffer.

Policy when the consumer (the receiver) falls behind (decision): the buffer holds at most
``max_events`` events; when a new chunk would exceed that, the OLDEST buffered chunks are dropped
until it fits (a chunk larger than the whole buffer is kept alone). Every drop is counted
(``stats['dropped_chunks']``, ``stats['dropped_events']``) and reported by the commands; the
receiver sees a time gap there, never reordered events. Memory is bounded by ``max_events`` plus
one chunk. Each chunk carries its arrival time (``time.monotonic()``) for latency reports
(``last_arrival``: the arrival of the chunk most recently handed out).
"""

from __future__ import annotations

import threading
import time
from collections import deque

import numpy as np

DEFAULT_MAX_EVENTS = 4_000_000


class LiveBuffer:
    live = True

    def __init__(self, source, max_events: int = DEFAULT_MAX_EVENTS):
        if max_events <= 0:
            raise ValueError("max_events must be > 0")
        self.source = source
        self.meta = source.meta
        self.max_events = int(max_events)
        self.q: deque[tuple[float, np.ndarray]] = deque()
        self.buffered = 0
        self.cv = threading.Condition()
        self.done = False
        self.error: BaseException | None = None
        self.last_arrival: float | None = None
        self.stats = {"received_chunks": 0, "received_events": 0, "dropped_chunks": 0, "dropped_events": 0,
                      "max_buffered_events": 0, "max_events": self.max_events}
        self.meta["live"] = self.stats
        self.thread = threading.Thread(target=self._pump, name="npulse-live-source", daemon=True)
        self.thread.start()

    def _pump(self) -> None:
        try:
            for chunk in self.source:
                self.put(chunk)
                if self.done:
                    break
        except BaseException as exc:  # handed to the consumer, raised there
            self.error = exc
        finally:
            with self.cv:
                self.done = True
                self.cv.notify_all()

    def put(self, chunk: np.ndarray, arrival: float | None = None) -> None:
        """Add one chunk (the reader thread; public for tests of the policy)."""
        now = time.monotonic() if arrival is None else arrival
        with self.cv:
            self.stats["received_chunks"] += 1
            self.stats["received_events"] += len(chunk)
            while self.q and self.buffered + len(chunk) > self.max_events:
                _, old = self.q.popleft()
                self.buffered -= len(old)
                self.stats["dropped_chunks"] += 1
                self.stats["dropped_events"] += len(old)
            self.q.append((now, chunk))
            self.buffered += len(chunk)
            self.stats["max_buffered_events"] = max(self.stats["max_buffered_events"], self.buffered)
            self.cv.notify_all()

    def __iter__(self):
        return self

    def __next__(self) -> np.ndarray:
        with self.cv:
            while not self.q and not self.done:
                self.cv.wait()
            if self.q:
                arrival, chunk = self.q.popleft()
                self.buffered -= len(chunk)
                self.last_arrival = arrival
                return chunk
        if self.error is not None:
            err, self.error = self.error, None
            raise err
        raise StopIteration

    def close(self) -> None:
        with self.cv:
            self.done = True
            self.cv.notify_all()
        self.source.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
