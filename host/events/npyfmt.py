"""NPY event files: a 1-D structured array, ideally of ``EVENT_DTYPE``.

Any structured dtype with fields x, y, t, p (or the aliases in dtype.py) is converted by the rules
of ``dtype.as_events``. The header is parsed without unpickling (object arrays are refused). The
data are read in blocks, so streaming needs no more memory than one chunk. A file shorter than its
header announces raises TruncatedFileError at the first missing record; a negative record count in
the header's shape, e.g. ``(-1,)``, raises CorruptFileError.
"""

from __future__ import annotations

import os

import numpy as np

from .dtype import EVENT_DTYPE, ConversionError, as_events, field_map
from .errors import CorruptFileError, EventFileError, EventValueError, TruncatedFileError, \
    UnsupportedFormatError
from .meta import new_meta
from .stream import DEFAULT_CHUNK_EVENTS, EventStream, check_chunk_events, finish_whole


def _open(path):
    path = os.fspath(path)
    try:
        f = open(path, "rb")
    except OSError as e:
        raise EventFileError(path, 0, f"cannot open: {e.strerror or e}") from None
    try:
        fmt = np.lib.format
        try:
            version = fmt.read_magic(f)
            if version == (1, 0):
                shape, fortran, dtype = fmt.read_array_header_1_0(f, max_header_size=65536)
            elif version == (2, 0):
                shape, fortran, dtype = fmt.read_array_header_2_0(f, max_header_size=65536)
            else:
                raise UnsupportedFormatError(path, 6, f"NPY version {version} not supported")
        except EventFileError:
            raise
        except Exception as e:  # numpy's header parser raises many kinds on garbage
            # (ValueError, SyntaxError, TypeError, KeyError, RecursionError, MemoryError, ...)
            raise CorruptFileError(path, 0, f"bad NPY header: {e}") from None
        if dtype.hasobject:
            raise UnsupportedFormatError(path, 0, "NPY with Python objects is refused")
        if dtype.names is None:
            raise UnsupportedFormatError(path, 0, f"NPY array is not structured (dtype {dtype})")
        if len(shape) != 1:
            raise UnsupportedFormatError(path, 0, f"NPY array must be 1-D, not shape {shape}")
        if not isinstance(shape[0], int) or shape[0] < 0:
            raise CorruptFileError(path, 0, f"bad NPY header: negative record count in shape {shape}")
        if dtype.itemsize == 0:
            raise UnsupportedFormatError(path, 0, "NPY dtype of zero size")
        try:
            field_map(dtype)
        except ConversionError as e:
            raise UnsupportedFormatError(path, 0, str(e)) from None
        meta = new_meta(path, "npy", "NumPy NPY", (), ())
        meta["data_offset"] = f.tell()
        meta["header"] = {"dtype": str(dtype), "shape": list(shape)}
        meta["npy_count"] = int(shape[0])
        meta["file_size"] = os.fstat(f.fileno()).st_size
    except BaseException:
        f.close()
        raise
    return f, meta, dtype


def _convert(arr: np.ndarray, meta: dict, first_index: int, itemsize: int) -> np.ndarray:
    try:
        return as_events(arr)
    except ConversionError as e:
        off = meta["data_offset"] + itemsize * (first_index + max(e.index, 0))
        raise CorruptFileError(meta["path"], off, str(e)) from None


def _read_block(f, dtype, count, meta, first_index):
    avail = max(0, meta["file_size"] - f.tell())
    want = count * dtype.itemsize
    buf = f.read(min(want, avail))  # never allocate more than the file holds
    got = len(buf) // dtype.itemsize
    if got < count:
        raise TruncatedFileError(
            meta["path"], meta["data_offset"] + (first_index + got) * dtype.itemsize,
            f"NPY header announces {meta['npy_count']} records, file ends at record "
            f"{first_index + got}")
    return np.frombuffer(buf, dtype=dtype, count=count)


def read_npy(path, strict: bool = False) -> tuple[np.ndarray, dict]:
    """Read a whole NPY event file: ``(events, meta)``."""
    f, meta, dtype = _open(path)
    with f:
        arr = _read_block(f, dtype, meta["npy_count"], meta, 0)
    ev = _convert(arr, meta, 0, dtype.itemsize)
    if ev.base is not None or not ev.flags.writeable:
        ev = ev.copy()
    return finish_whole(meta, ev, strict)


def iter_npy(path, chunk_events: int = DEFAULT_CHUNK_EVENTS, strict: bool = False) -> EventStream:
    """Stream an NPY event file in chunks of at most ``chunk_events`` events."""
    chunk_events = check_chunk_events(chunk_events)
    f, meta, dtype = _open(path)

    def gen():
        done = 0
        total = meta["npy_count"]
        while done < total:
            k = min(chunk_events, total - done)
            arr = _read_block(f, dtype, k, meta, done)
            ev = _convert(arr, meta, done, dtype.itemsize)
            yield ev.copy() if ev.base is not None or not ev.flags.writeable else ev
            done += k

    return EventStream(meta, gen(), strict=strict, on_close=f.close)


def write_npy(path, events: np.ndarray) -> None:
    """Write ``events`` as an NPY file of ``EVENT_DTYPE``."""
    path = os.fspath(path)
    try:
        ev = as_events(np.asarray(events))
    except ValueError as e:
        raise EventValueError(str(e)) from None
    try:
        with open(path, "wb") as f:
            np.save(f, np.ascontiguousarray(ev, dtype=EVENT_DTYPE), allow_pickle=False)
    except OSError as e:
        raise EventFileError(path, 0, f"cannot write: {e.strerror or e}") from None
