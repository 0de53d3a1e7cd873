"""CSV event files: a header line naming the columns, then one event per line.

Rule: the first line that is not blank and not a ``#`` comment is the header; it must name the
columns x, y, t and p (any order, case-insensitive, aliases of dtype.py allowed; other columns are
ignored). Each following non-blank, non-comment line holds integers separated by commas: x and y in
0..65535, t in µs (int64), p in {0, 1} or {-1, 1} (p > 0 is ON). A line that breaks these rules
raises CorruptFileError at the byte offset where the line starts. Lines may end in ``\\n`` or
``\\r\\n``. The writer writes ``x,y,t,p`` and one line per event.
"""

from __future__ import annotations

import io
import os
import warnings

import numpy as np

from .dtype import EVENT_DTYPE, FIELD_ALIASES, as_events
from .errors import CorruptFileError, EventFileError, EventValueError
from .meta import new_meta
from .stream import DEFAULT_CHUNK_EVENTS, EventStream, check_chunk_events, finish_whole

BLOCK_BYTES = 1 << 22


def _open(path):
    path = os.fspath(path)
    try:
        f = open(path, "rb")
    except OSError as e:
        raise EventFileError(path, 0, f"cannot open: {e.strerror or e}") from None
    try:
        offset = 0
        while True:
            line = f.readline(65536)
            if not line:
                raise CorruptFileError(path, offset, "CSV file has no header line")
            s = line.decode("utf-8", errors="replace").strip()
            if s and not s.startswith("#"):
                break
            offset += len(line)
        names = [c.strip().lower() for c in s.split(",")]
        cols = []
        for ours in ("x", "y", "t", "p"):
            for a in FIELD_ALIASES[ours]:
                if a in names:
                    cols.append(names.index(a))
                    break
            else:
                raise CorruptFileError(path, offset,
                                       f"CSV header {s[:80]!r} does not name column {ours!r}")
        meta = new_meta(path, "csv", "CSV", (), ())
        meta["header"] = {"columns": ",".join(names)}
        meta["data_offset"] = offset + len(line)
    except BaseException:
        f.close()
        raise
    return f, meta, cols


def _bad_line(block: bytes, base: int, cols: list[int], path: str, why: str):
    """Find the first line of ``block`` that breaks the rules; raise CorruptFileError there."""
    off = base
    need = max(cols) + 1
    for raw in block.split(b"\n"):
        here = off
        off += len(raw) + 1
        s = raw.decode("utf-8", errors="replace").split("#", 1)[0].strip()
        if not s:
            continue
        parts = s.split(",")
        if len(parts) < need:
            raise CorruptFileError(path, here, f"CSV line has {len(parts)} columns, needs {need}")
        try:
            x, y, t, p = (int(parts[c].strip()) for c in cols)
        except ValueError:
            raise CorruptFileError(path, here, f"CSV line {s[:60]!r} is not integers") from None
        if not (0 <= x <= 65535 and 0 <= y <= 65535):
            raise CorruptFileError(path, here, "CSV x or y outside 0..65535")
        if not -(1 << 63) <= t < (1 << 63):
            raise CorruptFileError(path, here, "CSV t outside int64")
        if p not in (-1, 0, 1):
            raise CorruptFileError(path, here, f"CSV p = {p} not in -1, 0, 1")
    raise CorruptFileError(path, base, f"CSV block does not parse: {why}")


def _parse(block: bytes, base: int, cols: list[int], path: str) -> np.ndarray:
    text = block.decode("utf-8", errors="replace")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "input contained no data"
            a = np.loadtxt(io.StringIO(text), delimiter=",", dtype=np.int64, comments="#",
                           usecols=cols, ndmin=2)
    except (ValueError, OverflowError, TypeError, IndexError) as e:
        _bad_line(block, base, cols, path, str(e))
    if a.shape[0] == 0:
        return np.empty(0, dtype=EVENT_DTYPE)
    x, y, t, p = a[:, 0], a[:, 1], a[:, 2], a[:, 3]
    if ((x < 0) | (x > 65535) | (y < 0) | (y > 65535) | (p < -1) | (p > 1)).any():
        _bad_line(block, base, cols, path, "value out of range")
    ev = np.empty(a.shape[0], dtype=EVENT_DTYPE)
    ev["x"] = x
    ev["y"] = y
    ev["t"] = t
    ev["p"] = p > 0
    return ev


def _blocks(f, meta, block_bytes):
    """Yield (bytes, offset) blocks of whole lines."""
    offset = meta["data_offset"]
    pending = b""
    while True:
        buf = f.read(block_bytes)
        if not buf:
            if pending:
                yield pending, offset
            return
        buf = pending + buf
        cut = buf.rfind(b"\n") + 1
        if cut == 0:
            pending = buf
            continue
        yield buf[:cut], offset
        offset += cut
        pending = buf[cut:]


def iter_csv(path, chunk_events: int = DEFAULT_CHUNK_EVENTS, strict: bool = False) -> EventStream:
    """Stream a CSV event file in chunks of at most ``chunk_events`` events."""
    chunk_events = check_chunk_events(chunk_events)
    f, meta, cols = _open(path)
    block_bytes = min(BLOCK_BYTES, max(4096, chunk_events * 16))

    def gen():
        for block, off in _blocks(f, meta, block_bytes):
            ev = _parse(block, off, cols, meta["path"])
            for s in range(0, len(ev), chunk_events):
                yield ev[s:s + chunk_events]

    return EventStream(meta, gen(), strict=strict, on_close=f.close)


def read_csv(path, strict: bool = False) -> tuple[np.ndarray, dict]:
    """Read a whole CSV event file: ``(events, meta)``."""
    f, meta, cols = _open(path)
    with f:
        parts = [_parse(b, off, cols, meta["path"]) for b, off in _blocks(f, meta, BLOCK_BYTES)]
    ev = np.concatenate(parts) if parts else np.empty(0, dtype=EVENT_DTYPE)
    return finish_whole(meta, ev, strict)


def write_csv(path, events: np.ndarray) -> None:
    """Write ``events`` as CSV with the header ``x,y,t,p``."""
    path = os.fspath(path)
    try:
        ev = as_events(np.asarray(events))
    except ValueError as e:
        raise EventValueError(str(e)) from None
    try:
        with open(path, "w", newline="\n") as f:
            f.write("x,y,t,p\n")
            step = 1 << 18
            for s in range(0, len(ev), step):
                c = ev[s:s + step]
                a = np.stack([c["x"].astype(np.int64), c["y"].astype(np.int64), c["t"],
                              c["p"].astype(np.int64)], axis=1)
                np.savetxt(f, a, fmt="%d", delimiter=",")
    except OSError as e:
        raise EventFileError(path, 0, f"cannot write: {e.strerror or e}") from None
