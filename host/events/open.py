"""Format detection and dispatch: ``read_events``, ``iter_events``, ``write_events``.

Detection, in order: NPY magic (``\\x93NUMPY``), HDF5 magic, ``#!AER-DAT`` (AEDAT 4.0 read, other
versions refused), a ``%`` header naming an encoding (``% evt 3.0`` / ``% format EVT3`` -> evt3,
``% evt 2.0`` / ``EVT2`` -> evt2, others refused), a ``%`` header of a DAT file (``% Data file
containing ...`` or ``% Version``, or the ``.dat`` extension), then the extension (``.csv``,
``.npy``, ``.dat``) or a CSV header line. A ``.raw`` file whose header names no encoding is
refused: EVT 2.0 and 3.0 cannot be told apart reliably; pass ``fmt=`` (CLI: ``--format``).
A forced ``fmt`` that contradicts what the file says of itself (its magic bytes, or the encoding
its ``%`` header names) is refused at once with ``UnsupportedFormatError``.
"""

from __future__ import annotations

import os

import numpy as np

from . import rawheader
from .errors import EventFileError, UnsupportedFormatError
from .stream import DEFAULT_CHUNK_EVENTS, EventStream

FORMATS = ("evt3", "evt2", "dat", "aedat4", "npy", "csv", "hdf5")
WRITE_FORMATS = ("evt3", "evt2", "dat", "npy", "csv")
_EXT_WRITE = {".raw": "evt3", ".npy": "npy", ".csv": "csv", ".dat": "dat"}


def _readers(fmt: str):
    if fmt == "evt3":
        from .evt3 import iter_evt3, read_evt3
        return read_evt3, iter_evt3
    if fmt == "evt2":
        from .evt2 import iter_evt2, read_evt2
        return read_evt2, iter_evt2
    if fmt == "dat":
        from .dat import iter_dat, read_dat
        return read_dat, iter_dat
    if fmt == "aedat4":
        from .aedat4 import iter_aedat4, read_aedat4
        return read_aedat4, iter_aedat4
    if fmt == "npy":
        from .npyfmt import iter_npy, read_npy
        return read_npy, iter_npy
    if fmt == "csv":
        from .csvfmt import iter_csv, read_csv
        return read_csv, iter_csv
    if fmt == "hdf5":
        from .hdf5 import iter_hdf5, read_hdf5
        return read_hdf5, iter_hdf5
    raise ValueError(f"unknown event format {fmt!r} (known: {', '.join(FORMATS)})")


def detect_format(path) -> str:
    """Name of the format of ``path`` (one of FORMATS); raise UnsupportedFormatError otherwise."""
    return _detect(path)[0]


_NAMES = {"evt3": "EVT 3.0", "evt2": "EVT 2.0", "npy": "NPY", "hdf5": "HDF5", "aedat4": "AEDAT 4"}


def _check_forced(path, fmt: str) -> None:
    """A forced ``fmt`` must not contradict the file's own magic bytes or header encoding."""
    try:
        found, certain = _detect(path)
    except EventFileError:
        return  # nothing certain to contradict: the reader reports what is wrong
    if certain and found != fmt:
        raise UnsupportedFormatError(os.fspath(path), 0, f"the file says it is {_NAMES.get(found, found)} "
                                     f"but the format given is {fmt!r} (--format / fmt=); drop it to detect")


def _detect(path) -> tuple[str, bool]:
    """(format, certain): certain when the magic bytes or the header's encoding say so."""
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower()
    try:
        with open(path, "rb") as f:
            head = f.read(64)
            if not head:
                raise UnsupportedFormatError(path, 0, "empty file")
            if head.startswith(b"\x93NUMPY"):
                return "npy", True
            if head.startswith(b"\x89HDF\r\n\x1a\n"):
                return "hdf5", True
            if head.startswith(b"#!AER-DAT"):
                return "aedat4", True
            if head.startswith(b"%"):
                f.seek(0)
                h = rawheader.read_header(f, path)
                enc = rawheader.encoding(h)
                if enc in ("evt3", "evt2"):
                    return enc, True
                if enc is not None:
                    raise UnsupportedFormatError(path, 0, f"RAW encoding {enc!r} not supported "
                                                 "(EVT 2.0 and EVT 3.0 are)")
                if ext == ".dat" or h.get("Data") is not None or h.get("Version") is not None:
                    return "dat", False
                if ext == ".raw":
                    raise UnsupportedFormatError(
                        path, 0, "RAW header names no encoding (% evt / % format); give the format: "
                        "--format evt3 or --format evt2 (Python: fmt='evt3')")
    except OSError as e:
        raise EventFileError(path, 0, f"cannot open: {e.strerror or e}") from None
    if ext == ".raw":
        raise UnsupportedFormatError(path, 0, "RAW file without a % header naming its encoding; "
                                     "give the format: --format evt3 or --format evt2 (Python: fmt='evt3')")
    if ext in (".csv", ".npy", ".dat"):
        return ext[1:], False
    if ext == ".aedat4":
        return "aedat4", False
    first = head.split(b"\n", 1)[0].decode("utf-8", errors="replace").lower()
    names = {c.strip() for c in first.split(",")}
    if {"x", "y"} <= names and names & {"t", "ts", "timestamp"}:
        return "csv", False
    raise UnsupportedFormatError(path, 0, "unrecognised event file format")


def read_events(path, fmt: str | None = None, strict: bool = False) -> tuple[np.ndarray, dict]:
    """Read a whole event file: ``(events of EVENT_DTYPE, meta)``; ``fmt`` overrides detection."""
    if fmt is not None:
        _check_forced(path, fmt)
    read, _ = _readers(fmt or detect_format(path))
    return read(path, strict=strict)


def iter_events(path, chunk_events: int = DEFAULT_CHUNK_EVENTS, fmt: str | None = None,
                strict: bool = False) -> EventStream:
    """Stream an event file: an EventStream (iterator of chunks, with ``.meta``)."""
    if fmt is not None:
        _check_forced(path, fmt)
    _, it = _readers(fmt or detect_format(path))
    return it(path, chunk_events=chunk_events, strict=strict)


def write_events(path, events: np.ndarray, fmt: str | None = None,
                 geometry: tuple[int, int] | None = None) -> None:
    """Write events; ``fmt`` defaults from the extension (.raw -> evt3, .npy, .csv, .dat)."""
    path_s = os.fspath(path)
    if fmt is None:
        fmt = _EXT_WRITE.get(os.path.splitext(path_s)[1].lower())
        if fmt is None:
            raise ValueError(f"cannot tell the format to write from {path_s!r}; use a .raw/.npy/.csv/.dat name "
                             "or give fmt=")
    if fmt == "evt3":
        from .evt3write import write_evt3
        write_evt3(path_s, events, geometry=geometry)
    elif fmt == "evt2":
        from .evt2write import write_evt2
        write_evt2(path_s, events, geometry=geometry)
    elif fmt == "dat":
        from .dat import write_dat
        write_dat(path_s, events, geometry=geometry)
    elif fmt == "npy":
        from .npyfmt import write_npy
        write_npy(path_s, events)
    elif fmt == "csv":
        from .csvfmt import write_csv
        write_csv(path_s, events)
    else:
        raise ValueError(f"cannot write format {fmt!r} (writable: {', '.join(WRITE_FORMATS)})")
