"""Prophesee DAT reader and writer (CD events).

Layout: the ``%`` header (rawheader.py; ``% Width W`` / ``% Height H`` give the geometry), then
two bytes: event type (0 = Event2d or 12 = EventCD; others are refused) and event size (8, or more
with trailing fields that are ignored), then little-endian records of that size:

- bytes 0..3: uint32 timestamp, µs;
- bytes 4..7: uint32 word: x = bits 13..0, y = bits 27..14, polarity = bit 28 (1 = ON).

The 32-bit timestamp is unwrapped: a decrease of more than 2^31 µs is a wrap (+2^32); a smaller
decrease is kept and counted as the anomaly ``time_backwards``. A trailing partial record is not
decoded and is counted as ``truncated_tail_bytes``.
"""

from __future__ import annotations

import os

import numpy as np

from . import rawheader
from .dtype import EVENT_DTYPE, as_events
from .errors import CorruptFileError, EventFileError, EventValueError, TruncatedFileError, \
    UnsupportedFormatError
from .meta import new_meta, note_anomaly
from .stream import DEFAULT_CHUNK_EVENTS, EventStream, check_chunk_events, finish_whole

CD_TYPES = (0, 12)
ANOMALIES = ("time_backwards", "truncated_tail_bytes")


class _DatState:
    def __init__(self):
        self.last = -1  # last raw timestamp
        self.loops = 0


def _open(path):
    path = os.fspath(path)
    try:
        f = open(path, "rb")
    except OSError as e:
        raise EventFileError(path, 0, f"cannot open: {e.strerror or e}") from None
    try:
        h = rawheader.read_header(f, path)
        ts = f.read(2)
        if len(ts) < 2:
            raise TruncatedFileError(path, h.data_offset + len(ts),
                                     "DAT file ends before its event type and size bytes")
        typ, size = ts[0], ts[1]
        if typ not in CD_TYPES:
            raise UnsupportedFormatError(path, h.data_offset,
                                         f"DAT event type {typ} is not CD (0 or 12)")
        if size < 8:
            raise CorruptFileError(path, h.data_offset + 1, f"DAT event size {size} < 8")
        meta = new_meta(path, "dat", "Prophesee DAT", (), ANOMALIES)
        meta["header"] = dict(h.fields)
        meta["data_offset"] = h.data_offset + 2
        meta["event_type"] = int(typ)
        meta["event_size"] = int(size)
        geo, src = rawheader.geometry(h)
        if geo is not None:
            meta["geometry"] = list(geo)
            meta["geometry_source"] = src
    except BaseException:
        f.close()
        raise
    return f, meta


def _decode(raw: np.ndarray, size: int, first_index: int, st: _DatState, meta: dict) -> np.ndarray:
    """Decode ``raw`` (uint8, n * size bytes) into events; update unwrap state and anomalies."""
    recs = raw.reshape(-1, size)[:, :8].copy().view("<u4")
    ts = recs[:, 0].astype(np.int64)
    word = recs[:, 1]
    ev = np.empty(len(ts), dtype=EVENT_DTYPE)
    ev["x"] = word & 0x3FFF
    ev["y"] = (word >> 14) & 0x3FFF
    ev["p"] = (word >> 28) & 1
    if len(ts):
        prev = np.empty_like(ts)
        prev[0] = st.last if st.last >= 0 else ts[0]
        prev[1:] = ts[:-1]
        d = ts - prev
        wraps = d < -(1 << 31)
        back = (d < 0) & ~wraps
        loops = st.loops + np.cumsum(wraps)
        ev["t"] = ts + (loops << 32)
        nb = int(np.count_nonzero(back))
        if nb:
            i = int(np.flatnonzero(back)[0])
            note_anomaly(meta, "time_backwards", meta["data_offset"] + (first_index + i) * size, nb)
        st.loops = int(loops[-1])
        st.last = int(ts[-1])
    return ev


def read_dat(path, strict: bool = False) -> tuple[np.ndarray, dict]:
    """Read a whole DAT file: ``(events, meta)``."""
    f, meta = _open(path)
    with f:
        size = meta["event_size"]
        raw = np.fromfile(f, dtype=np.uint8)
    n = len(raw) // size
    tail = len(raw) - n * size
    ev = _decode(raw[: n * size], size, 0, _DatState(), meta)
    if tail:
        note_anomaly(meta, "truncated_tail_bytes", meta["data_offset"] + n * size, tail)
    return finish_whole(meta, ev, strict)


def iter_dat(path, chunk_events: int = DEFAULT_CHUNK_EVENTS, strict: bool = False) -> EventStream:
    """Stream a DAT file in chunks of at most ``chunk_events`` events."""
    chunk_events = check_chunk_events(chunk_events)
    f, meta = _open(path)
    size = meta["event_size"]

    def gen():
        st = _DatState()
        index = 0
        while True:
            buf = f.read(chunk_events * size)
            n = len(buf) // size
            if n:
                yield _decode(np.frombuffer(buf, dtype=np.uint8, count=n * size), size, index,
                              st, meta)
                index += n
            if len(buf) < chunk_events * size:
                tail = len(buf) - n * size
                if tail:
                    note_anomaly(meta, "truncated_tail_bytes",
                                 meta["data_offset"] + index * size, tail)
                break

    return EventStream(meta, gen(), strict=strict, on_close=f.close)


def write_dat(path, events: np.ndarray, geometry: tuple[int, int] | None = None) -> None:
    """Write ``events`` to a DAT file (type 12, size 8). Needs 0 <= x, y < 16384, t >= 0,
    the first t below 2^32 and no step back in t of 2^31 µs or more."""
    path = os.fspath(path)
    try:
        ev = as_events(np.asarray(events))
    except ValueError as e:
        raise EventValueError(str(e)) from None
    t = ev["t"]
    if len(ev):
        if int(ev["x"].max()) >= 1 << 14 or int(ev["y"].max()) >= 1 << 14:
            raise EventValueError("DAT holds x and y below 16384 only")
        if int(t.min()) < 0 or int(t[0]) >= 1 << 32:
            raise EventValueError("DAT needs t >= 0 and the first t below 2^32 µs")
        d = np.diff(t)
        if len(d) and (int(d.min()) <= -(1 << 31) or int(d.max()) >= 1 << 31):
            raise EventValueError("DAT cannot hold steps in t of 2^31 µs or more")
        if geometry is None:
            geometry = (int(ev["x"].max()) + 1, int(ev["y"].max()) + 1)
    lines = ["Data file containing CD events", "Version 2"]
    if geometry is not None:
        lines += [f"Width {int(geometry[0])}", f"Height {int(geometry[1])}"]
    rec = np.empty((len(ev), 2), dtype="<u4")
    rec[:, 0] = t & 0xFFFFFFFF
    rec[:, 1] = (ev["x"].astype(np.uint32) | (ev["y"].astype(np.uint32) << 14)
                 | (ev["p"].astype(np.uint32) << 28))
    try:
        with open(path, "wb") as f:
            f.write("".join(f"% {ln}\n" for ln in lines).encode())
            f.write(bytes([12, 8]))
            rec.tofile(f)
    except OSError as e:
        raise EventFileError(path, 0, f"cannot write: {e.strerror or e}") from None
