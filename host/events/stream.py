"""``EventStream``: an iterator over the event chunks of one file, carrying the file's ``meta``.

Chunks are arrays of ``EVENT_DTYPE`` with at most ``chunk_events`` events each (the last may be
shorter; none is empty). Memory is bounded by the chunk size plus one input block, whatever the
file size. ``meta`` (see meta.py) holds what the header says from the start; counts and
``n_events`` grow as chunks are read, and are final once the iterator is exhausted.

With ``strict=True`` the first anomaly (see README.md, "Bad input") raises an EventFileError at its
byte offset instead of being skipped and counted.
"""

from __future__ import annotations

from typing import Callable, Iterator

import numpy as np
from numba import njit

from .dtype import EVENT_DTYPE, concat_events
from .errors import CorruptFileError

DEFAULT_CHUNK_EVENTS = 1 << 20
MIN_CHUNK_EVENTS = 16


def count_out_of_geometry(meta: dict, chunk: np.ndarray, first_index: int) -> None:
    """Events outside the file's stated geometry (x >= width or y >= height; not for an inferred
    geometry) are kept and counted as the anomaly ``out_of_geometry``; ``meta['first_out_of_geometry']``
    names the first (event index, x, y). Byte offsets are the format readers' business: when no other
    anomaly has set ``first_anomaly_offset`` by the end of the file, it is set to the start of the data
    (``data_offset``; ``_settle_offset``), the same whole and streamed; ``strict`` stops at once."""
    g = checked_geometry(meta)
    if g is None or not len(chunk):
        return
    n, i = _outside(chunk["x"], chunk["y"], g[0], g[1])
    note_out_of_geometry(meta, chunk, first_index, int(n), int(i))


def checked_geometry(meta: dict) -> tuple[int, int] | None:
    """The (width, height) events are checked against: the file's stated geometry (None when there
    is none or it is inferred from the events: then nothing is out of it)."""
    g = meta.get("geometry")
    if not g or meta.get("geometry_source") in (None, "inferred"):
        return None
    return int(g[0]), int(g[1])


def note_out_of_geometry(meta: dict, chunk: np.ndarray, first_index: int, n: int, i: int) -> None:
    """Count ``n`` events of ``chunk`` (the stream's events from ``first_index`` on) outside the
    geometry, the first at ``chunk[i]``: ``count_out_of_geometry``'s record, for readers that find
    them while decoding (the RAW word kernels)."""
    if not n:
        return
    meta["anomalies"]["out_of_geometry"] = meta["anomalies"].get("out_of_geometry", 0) + int(n)
    if meta.get("first_out_of_geometry") is None:
        i = int(i)
        meta["first_out_of_geometry"] = {"event": first_index + i, "x": int(chunk["x"][i]),
                                         "y": int(chunk["y"][i])}


@njit(cache=True, nogil=True)
def _outside(x, y, width, height):
    """(count of events with x >= width or y >= height, index of the first; -1 when none): one pass
    over the chunk, no temporary arrays."""
    n = 0
    first = -1
    for i in range(x.size):
        if x[i] >= width or y[i] >= height:
            if n == 0:
                first = i
            n += 1
    return n, first


def _settle_offset(meta: dict) -> None:
    if meta["first_anomaly_offset"] is None and meta["anomalies"].get("out_of_geometry"):
        meta["first_anomaly_offset"] = int(meta.get("data_offset") or 0)


def _strict_fault(meta: dict) -> bool:
    return meta["first_anomaly_offset"] is not None or bool(meta["anomalies"].get("out_of_geometry"))


def _strict_offset(meta: dict) -> int:
    off = meta["first_anomaly_offset"]
    return int(meta.get("data_offset") or 0) if off is None else off


def _strict_message(meta: dict) -> str:
    names = [f"{k}={v}" for k, v in meta["anomalies"].items() if v]
    msg = "anomaly in strict mode: " + ", ".join(names)
    f = meta.get("first_out_of_geometry")
    if f is not None:
        msg += f" (first event outside the {meta['geometry'][0]}x{meta['geometry'][1]} geometry: #{f['event']} at " \
               f"({f['x']}, {f['y']}))"
    return msg


def check_chunk_events(chunk_events: int) -> int:
    chunk_events = int(chunk_events)
    if chunk_events < MIN_CHUNK_EVENTS:
        raise ValueError(f"chunk_events must be at least {MIN_CHUNK_EVENTS}, not {chunk_events}")
    return chunk_events


class EventStream:
    """Iterate chunks of events from one file; ``meta`` describes the file (see meta.py)."""

    def __init__(self, meta: dict, chunks: Iterator[np.ndarray], strict: bool = False,
                 on_close: Callable[[], None] | None = None,
                 count_geometry: Callable[[dict, np.ndarray, int], None] | None = None):
        """``count_geometry(meta, chunk, first_index)``: what counts a chunk's events outside the
        geometry (default ``count_out_of_geometry``, a pass over the chunk; the RAW readers count
        them while decoding and pass their own record, ``note_out_of_geometry``)."""
        self.meta = meta
        self._count_geometry = count_geometry or count_out_of_geometry
        self._chunks = chunks
        self._strict = strict
        self._on_close = on_close
        self._infer = meta["geometry"] is None
        self._max_x = -1
        self._max_y = -1
        self._done = False

    def __iter__(self) -> "EventStream":
        return self

    def __next__(self) -> np.ndarray:
        if self._done:
            raise StopIteration
        try:
            while True:
                chunk = next(self._chunks)
                self._check_strict()
                if len(chunk):
                    break
        except StopIteration:
            self._check_strict()
            self._finish()
            raise
        except BaseException:
            self.close()
            raise
        assert chunk.dtype == EVENT_DTYPE
        self._count_geometry(self.meta, chunk, self.meta["n_events"])
        self._check_strict()
        self.meta["n_events"] += len(chunk)
        if self._infer:
            self._max_x = max(self._max_x, int(chunk["x"].max()))
            self._max_y = max(self._max_y, int(chunk["y"].max()))
        return chunk

    def _check_strict(self) -> None:
        if self._strict and _strict_fault(self.meta):
            raise CorruptFileError(self.meta["path"], _strict_offset(self.meta), _strict_message(self.meta))

    def _finish(self) -> None:
        _settle_offset(self.meta)
        self._done = True
        self.meta["complete"] = True
        if self._infer and self._max_x >= 0:
            self.meta["geometry"] = [self._max_x + 1, self._max_y + 1]
            self.meta["geometry_source"] = "inferred"
        self.close()

    def close(self) -> None:
        self._done = True
        close = getattr(self._chunks, "close", None)
        if close is not None:
            close()
        if self._on_close is not None:
            self._on_close()
            self._on_close = None

    def __enter__(self) -> "EventStream":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def read_all(self) -> np.ndarray:
        """Concatenate all remaining chunks (empty array of EVENT_DTYPE when none)."""
        parts = list(self)
        if not parts:
            return np.empty(0, dtype=EVENT_DTYPE)
        return parts[0] if len(parts) == 1 else concat_events(parts)


def finish_whole(meta: dict, events: np.ndarray, strict: bool, geometry_counted: bool = False
                 ) -> tuple[np.ndarray, dict]:
    """Shared tail of whole-file readers: out-of-geometry count (unless the reader counted them,
    ``geometry_counted``), strict check, n_events, inferred geometry."""
    if not geometry_counted:
        count_out_of_geometry(meta, events, 0)
    if strict and _strict_fault(meta):
        raise CorruptFileError(meta["path"], _strict_offset(meta), _strict_message(meta))
    _settle_offset(meta)
    meta["n_events"] = int(len(events))
    meta["complete"] = True
    if meta["geometry"] is None and len(events):
        meta["geometry"] = [int(events["x"].max()) + 1, int(events["y"].max()) + 1]
        meta["geometry_source"] = "inferred"
    return events, meta


def rechunk(parts, chunk_events: int):
    """Regroup an iterator of event arrays into chunks of exactly ``chunk_events`` (last shorter)."""
    buf = np.empty(chunk_events, dtype=EVENT_DTYPE)
    n = 0
    for a in parts:
        s = 0
        while s < len(a):
            k = min(chunk_events - n, len(a) - s)
            buf[n:n + k] = a[s:s + k]
            n += k
            s += k
            if n == chunk_events:
                yield buf
                buf = np.empty(chunk_events, dtype=EVENT_DTYPE)
                n = 0
    if n:
        yield buf[:n]
