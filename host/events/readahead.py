"""``read_ahead(chunks, depth)``: iterate over ``chunks`` (any iterable, e.g. an event stream) while
a thread already reads the next ones, at most ``depth`` ahead: reading a file (its decoder kernels
release the GIL) overlaps decoding. The items and their order are those of ``chunks``; an exception
raised while reading is raised to the consumer at the item where it happened. Leaving the loop early
(break, exception) stops the thread before ``read_ahead`` returns, so the source can be closed."""

from __future__ import annotations

import queue
import threading

_END = object()


def read_ahead(chunks, depth: int = 2):
    q: queue.Queue = queue.Queue(maxsize=max(1, depth))
    stop = threading.Event()

    def put(item) -> bool:
        while not stop.is_set():
            try:
                q.put(item, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def reader() -> None:
        try:
            for c in chunks:
                if not put((c, None)):
                    return
        except BaseException as exc:  # handed to the consumer, raised there
            put((_END, exc))
            return
        put((_END, None))

    th = threading.Thread(target=reader, name="npulse-read-ahead", daemon=True)
    th.start()
    try:
        while True:
            item, exc = q.get()
            if item is _END:
                if exc is not None:
                    raise exc
                return
            yield item
            item = None  # not kept while waiting for the next one (a chunk's buffer can be reused by then)
    finally:
        stop.set()
        th.join()
