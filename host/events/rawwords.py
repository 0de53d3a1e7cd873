"""Shared driver for word-stream RAW encodings (EVT 2.0, EVT 3.0): header, block reads, kernel calls.

A format supplies a numba kernel with the signature::

    kernel(words, pos, word_base, out, n, cap, state, counts, geo) -> (pos, n)

It decodes ``words[pos:]`` into the output records ``out`` (``EVENT_DTYPE``, one record per event
written at once, not four strided columns) from index ``n`` and stops early when fewer than
``max_per_word`` output slots are left, so that the caller can hand out the chunk and call again
with a fresh buffer. ``state`` (int64) carries the decoder state across calls, so a word stream cut
anywhere decodes exactly as the whole stream. ``counts`` (int64) holds the per-format skipped and
anomaly counters in the order of ``WordFormat.skipped + WordFormat.anomalies``, then one slot with
the global index of the first anomalous word (-1 while none). ``geo`` (int64, ``geometry_record``):
the kernel counts the events it writes outside (width, height) = ``geo[:2]`` in ``geo[2]`` and keeps
the first one's index in ``out`` in ``geo[3]`` while that is < 0 (the readers' out-of-geometry
count, ``stream.note_out_of_geometry``, in the decoding pass: a pass of its own over each chunk's
records cost ~1 ns per event on bench-dense).

A trailing partial word (file size minus header not a multiple of the word size) is not decoded;
it is counted as the anomaly ``truncated_tail_bytes`` at its byte offset.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from typing import Callable

import numpy as np

from . import rawheader
from .dtype import EVENT_DTYPE
from .errors import EventFileError
from .meta import new_meta, note_anomaly
from .stream import EventStream, check_chunk_events, checked_geometry, finish_whole, note_out_of_geometry


_FREE_REFS = 3  # sys.getrefcount of a pool buffer that nothing outside the pool refers to


@dataclass(frozen=True)
class WordFormat:
    name: str  # "evt3"
    format_name: str  # "Prophesee RAW EVT 3.0"
    word_dtype: str  # "<u2"
    kernel: Callable
    max_per_word: int  # most events one word can produce
    skipped: tuple[str, ...]
    anomalies: tuple[str, ...]  # decoded by the kernel; "truncated_tail_bytes" is added here
    make_state: Callable[[int], np.ndarray]  # time offset (µs) -> initial state

    @property
    def word_size(self) -> int:
        return np.dtype(self.word_dtype).itemsize


NO_LIMIT = 2**62  # a geometry record's bound when nothing is checked


def geometry_record(geometry: tuple[int, int] | None = None) -> np.ndarray:
    """The word kernels' out-of-geometry record: [width, height, count, first index] (None: no
    geometry to check, nothing is counted)."""
    w, h = geometry if geometry is not None else (NO_LIMIT, NO_LIMIT)
    return np.array([w, h, 0, -1], dtype=np.int64)


def _open(path, wf: WordFormat, header: rawheader.RawHeader | None = None):
    path = os.fspath(path)
    try:
        f = open(path, "rb")
    except OSError as e:
        raise EventFileError(path, 0, f"cannot open: {e.strerror or e}") from None
    try:
        if header is None:
            header = rawheader.read_header(f, path)
        else:
            f.seek(header.data_offset)
        meta = new_meta(path, wf.name, wf.format_name, wf.skipped,
                        wf.anomalies + ("truncated_tail_bytes",))
        meta["header"] = dict(header.fields)
        meta["data_offset"] = header.data_offset
        geo, src = rawheader.geometry(header)
        if geo is not None:
            meta["geometry"] = list(geo)
            meta["geometry_source"] = src
        state = wf.make_state(rawheader.time_offset(header, path))
        counts = np.zeros(len(wf.skipped) + len(wf.anomalies) + 1, dtype=np.int64)
        counts[-1] = -1
    except BaseException:
        f.close()
        raise
    return f, header, meta, state, counts


def _sync(meta: dict, wf: WordFormat, counts: np.ndarray) -> None:
    k = 0
    for name in wf.skipped:
        meta["skipped"][name] = int(counts[k])
        k += 1
    for name in wf.anomalies:
        meta["anomalies"][name] = int(counts[k])
        k += 1
    if counts[-1] >= 0:
        off = meta["data_offset"] + wf.word_size * int(counts[-1])
        if meta["first_anomaly_offset"] is None or off < meta["first_anomaly_offset"]:
            meta["first_anomaly_offset"] = off


def read_raw(path, wf: WordFormat, strict: bool = False, header=None) -> tuple[np.ndarray, dict]:
    """Decode a whole RAW file of format ``wf`` in one pass."""
    f, header, meta, state, counts = _open(path, wf, header)
    with f:
        size = os.fstat(f.fileno()).st_size
        nbytes = max(0, size - header.data_offset)
        nw = nbytes // wf.word_size
        words = np.fromfile(f, dtype=wf.word_dtype, count=nw)
    words.flags.writeable = False  # same numba signature as the read-only blocks of iter_raw
    tail = nbytes - len(words) * wf.word_size
    nw = len(words)
    # Untouched pages of a large np.empty cost no memory, and resize() reallocs in place
    # (mremap), so over-estimating and growing are both cheap.
    cap = min(wf.max_per_word, 2) * nw + 64
    out = np.empty(cap, dtype=EVENT_DTYPE)
    geo = geometry_record(checked_geometry(meta))
    n = 0
    pos = 0
    while pos < nw:
        pos, n = wf.kernel(words, pos, 0, out, n, cap, state, counts, geo)
        if pos < nw:  # output full: grow by the event/word ratio seen so far
            ratio = max(1.0, n / max(pos, 1))
            cap = n + int((nw - pos) * ratio * 1.25) + 64 + wf.max_per_word
            out.resize((cap,), refcheck=False)
    _sync(meta, wf, counts)
    if tail:
        note_anomaly(meta, "truncated_tail_bytes", size - tail, tail)
    if cap > n + n // 8 + 1024:
        out.resize((n,), refcheck=False)  # shrink in place (realloc), no second copy
    note_out_of_geometry(meta, out[:n], 0, int(geo[2]), int(geo[3]))
    return finish_whole(meta, out[:n], strict, geometry_counted=True)


class _ChunkPool:
    """Output buffers for the chunks of one stream, each reused once nothing refers to it any more.

    A chunk handed out is a view of its buffer (``out[:n]``), and every view of it (slices, field
    columns, ...) holds a reference to that buffer; so a buffer that only this pool refers to
    cannot be seen by anyone and can be written again. Reusing them saves the page faults (and the
    kernel's zeroing of fresh pages) of a new 13 MB array per chunk; a consumer that keeps its
    chunks simply makes the pool allocate new ones."""

    def __init__(self, cap: int, most: int = 8):
        self.cap, self.most = cap, most
        self.bufs: list[np.ndarray] = []

    def take(self) -> np.ndarray:
        for b in self.bufs:
            if sys.getrefcount(b) <= _FREE_REFS:  # the list's reference, the loop's, the call's
                return b
        b = np.empty(self.cap, dtype=EVENT_DTYPE)
        if len(self.bufs) < self.most:
            self.bufs.append(b)
        return b


def iter_raw(path, wf: WordFormat, chunk_events: int, strict: bool = False,
             header=None) -> EventStream:
    """Stream a RAW file of format ``wf`` in chunks of at most ``chunk_events`` events."""
    chunk_events = check_chunk_events(chunk_events)
    f, header, meta, state, counts = _open(path, wf, header)
    ws = wf.word_size
    block_bytes = max(chunk_events, 4096) * ws
    geo = geometry_record(checked_geometry(meta))
    handed = [0, -1]  # the out-of-geometry count of the chunk last handed out, its first one's index

    def count_geometry(meta, chunk, first_index):  # EventStream's, for the chunk gen() just handed out
        note_out_of_geometry(meta, chunk, first_index, handed[0], handed[1])

    def hand_out():
        handed[0], handed[1] = int(geo[2]), int(geo[3])
        geo[2], geo[3] = 0, -1

    def gen():
        cap = chunk_events
        pool = _ChunkPool(cap)
        out = pool.take()
        n = 0
        base = 0
        # one block read into the same buffer each time (no bytes object, no copy), after the partial
        # word the last block left (``carry`` bytes at its start)
        raw = np.empty(block_bytes + ws, dtype=np.uint8)
        view = memoryview(raw)
        carry = 0
        offset = header.data_offset
        while True:
            got = f.readinto(view[carry:carry + block_bytes])
            if not got:
                break
            have = carry + got
            usable = have - have % ws
            words = raw[:usable].view(wf.word_dtype)
            words.flags.writeable = False  # the kernel's signature of read_raw's words
            pos = 0
            nw = len(words)
            while pos < nw:
                pos, n = wf.kernel(words, pos, base, out, n, cap, state, counts, geo)
                _sync(meta, wf, counts)
                if n + wf.max_per_word > cap:
                    hand_out()
                    yield out[:n]
                    out = pool.take()
                    n = 0
            base += nw
            offset += usable
            carry = have - usable
            if carry:
                raw[:carry] = raw[usable:have]
        if carry:
            note_anomaly(meta, "truncated_tail_bytes", offset, carry)
        if n:
            hand_out()
            yield out[:n]

    return EventStream(meta, gen(), strict=strict, on_close=f.close, count_geometry=count_geometry)
