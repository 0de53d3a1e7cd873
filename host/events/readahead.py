"""``read_ahead(chunks, depth)``: iterate over ``chunks`` (any iterable, e.g. an event stream) while
a thread already reads the next ones, at most ``depth`` ahead: reading a file (its decoder kernels
release the GIL) overlaps decoding. The items and their order are those of ``chunks``; an exception
raised while reading is raised to the consumer at the item where it happened. Leaving the loop early
(break, exception) stops the thread before ``read_ahead`` returns, so the source can be closed.

``ReadAhead(chunks, ahead)``: the same thread with a consumer's ``get(block)`` (``Receiver.decode_chunks``
asks between steps whether the next chunk is there, without waiting): at most ``ahead`` items read
or being read and not yet taken. ``ahead=1``: the thread reads the next item only once the one
before it was taken, so an event stream's chunk buffers in use are the consumer's and one more.
``nice``: the reading thread runs this much nicer than the thread that made it (Linux, where nice
values are per thread; elsewhere ignored): with more threads than cores it gets the CPU when the
stages it feeds wait, not in their place (on 2 cores, ``--workers 2`` runs the filter thread, the
main thread and the reader: issue 17, docs/results/measured.md, the branch workers2 row)."""

from __future__ import annotations

import os
import queue
import sys
import threading

_END = object()
EMPTY = object()  # ``ReadAhead.get(block=False)``: nothing read yet


class ReadAhead:
    """Items of ``chunks`` read on a thread, ``get()`` in order; ``END`` after the last (``get``
    raises what reading raised, at its place). ``close()`` stops and joins the thread."""

    END = _END

    def __init__(self, chunks, ahead: int = 1, nice: int = 0):
        self._nice = nice
        self._q: queue.Queue = queue.Queue()
        self._slots = threading.Semaphore(max(1, ahead))
        self._stop = threading.Event()
        self._done = False
        self._th = threading.Thread(target=self._reader, args=(chunks,), name="npulse-read-ahead", daemon=True)
        self._th.start()

    def _reader(self, chunks) -> None:
        if self._nice > 0 and sys.platform.startswith("linux"):
            _renice_this_thread(self._nice)
        try:
            it = iter(chunks)
            while True:
                while not self._slots.acquire(timeout=0.1):
                    if self._stop.is_set():
                        return
                if self._stop.is_set():
                    return
                item = next(it, _END)
                self._q.put((item, None))
                if item is _END:
                    return
                item = None  # not kept while the next is read
        except BaseException as exc:  # handed to the consumer, raised there
            self._q.put((_END, exc))

    def get(self, block: bool = True):
        """The next item, ``END`` after the last, or ``EMPTY`` (``block=False``) when it is not read yet."""
        if self._done:
            return _END
        try:
            item, exc = self._q.get(block)
        except queue.Empty:
            return EMPTY
        if item is _END:
            self._done = True
            if exc is not None:
                raise exc
            return _END
        self._slots.release()
        return item

    def close(self) -> None:
        self._stop.set()
        self._th.join()


def _renice_this_thread(by: int) -> None:
    """Make the calling thread ``by`` nicer (Linux: ``setpriority`` on its thread id; a nice value
    can always be raised, up to 19). Nothing when the system refuses."""
    tid = threading.get_native_id()
    try:
        os.setpriority(os.PRIO_PROCESS, tid, min(19, os.getpriority(os.PRIO_PROCESS, tid) + by))
    except OSError:
        pass


def read_ahead(chunks, depth: int = 2):
    ra = ReadAhead(chunks, ahead=max(1, depth) + 1)  # ``depth`` read and waiting, one more being read
    try:
        while True:
            item = ra.get()
            if item is _END:
                return
            yield item
            item = None  # not kept while waiting for the next one (a chunk's buffer can be reused by then)
    finally:
        ra.close()
