"""The one event type of npulse and conversion of look-alike arrays into it.

``EVENT_DTYPE`` is a packed structured dtype, 13 bytes per event:

===== ======= ==================================================
field type    meaning
===== ======= ==================================================
x     <u2     pixel column, 0 = left
y     <u2     pixel row, 0 = top
t     <i8     timestamp in microseconds (µs), sensor time base
p     i1      polarity: 1 = ON (brightness up), 0 = OFF
===== ======= ==================================================

Every reader returns arrays of exactly this dtype.
"""

from __future__ import annotations

import numpy as np

EVENT_DTYPE = np.dtype([("x", "<u2"), ("y", "<u2"), ("t", "<i8"), ("p", "i1")])

# Field names accepted from other tools' structured arrays (first match wins).
FIELD_ALIASES = {
    "x": ("x",),
    "y": ("y",),
    "t": ("t", "ts", "timestamp"),
    "p": ("p", "polarity", "on"),
}


def empty_events(n: int = 0) -> np.ndarray:
    """An uninitialised event array of length ``n``."""
    return np.empty(n, dtype=EVENT_DTYPE)


def make_events(x, y, t, p) -> np.ndarray:
    """Build an event array from four equal-length sequences (no range checks beyond numpy's casts)."""
    x = np.asarray(x)
    ev = np.empty(x.shape[0], dtype=EVENT_DTYPE)
    ev["x"] = x
    ev["y"] = y
    ev["t"] = t
    ev["p"] = p
    return ev


def concat_events(parts) -> np.ndarray:
    """``np.concatenate(parts)`` for event arrays (1-D, one structured dtype), copied as their
    bytes: numpy concatenates a packed (unaligned) structured dtype item by item with a generic
    copy, ~30x slower than the same bytes as uint8 (1.6 ms against 53 µs for 86,000 events: the
    receiver joins a step's events across two reader chunks, ``Receiver._take_step_events``).
    The same array as ``np.concatenate`` (dtype, values); anything else goes to ``np.concatenate``."""
    parts = list(parts)
    if len(parts) < 2:
        return np.concatenate(parts)
    dt = parts[0].dtype
    if dt.names is None or any(a.ndim != 1 or a.dtype != dt or not a.flags.c_contiguous for a in parts):
        return np.concatenate(parts)
    return np.concatenate([a.view(np.uint8) for a in parts]).view(dt)


class ConversionError(ValueError):
    """A structured array cannot be converted; ``index`` is the first offending element or -1."""

    def __init__(self, message: str, index: int = -1):
        super().__init__(message)
        self.index = index


def field_map(dtype: np.dtype) -> dict[str, str]:
    """Map our field names to the names used in ``dtype``; raise ConversionError if one is missing."""
    names = dtype.names or ()
    found = {}
    for ours, aliases in FIELD_ALIASES.items():
        for a in aliases:
            if a in names:
                if dtype.fields[a][0].shape != () or dtype.fields[a][0].names is not None:
                    raise ConversionError(f"field {a!r} is not a scalar ({dtype.fields[a][0]})")
                found[ours] = a
                break
        else:
            raise ConversionError(
                f"structured array has no field {ours!r} (fields: {', '.join(names) or 'none'})"
            )
    return found


def as_events(arr: np.ndarray) -> np.ndarray:
    """Convert a structured array with fields x, y, t, p (or aliases) to ``EVENT_DTYPE``.

    Rules: x and y must be integers in 0..65535; t must be integer (µs); p may be bool or integer,
    with ``p > 0`` meaning ON (1) and ``p <= 0`` OFF (0), so both the 0/1 and the -1/+1 conventions
    read correctly. Arrays already of ``EVENT_DTYPE`` are returned as they are (no copy).
    Raises ConversionError (a ValueError) naming the first offending element.
    """
    if arr.dtype == EVENT_DTYPE:
        return arr
    if arr.dtype.names is None:
        raise ConversionError(f"not a structured array (dtype {arr.dtype})")
    fm = field_map(arr.dtype)
    out = np.empty(arr.shape[0], dtype=EVENT_DTYPE)
    for name in ("x", "y"):
        col = arr[fm[name]]
        if col.dtype.kind not in "ui":
            raise ConversionError(f"field {fm[name]!r} must be integer, not {col.dtype}")
        if col.dtype.kind == "i" or col.dtype.itemsize > 2:
            bad = np.flatnonzero((col < 0) | (col > 65535))
            if bad.size:
                i = int(bad[0])
                raise ConversionError(f"{name} = {int(col[i])} outside 0..65535", i)
        out[name] = col
    tcol = arr[fm["t"]]
    if tcol.dtype.kind not in "ui":
        raise ConversionError(f"field {fm['t']!r} must be integer microseconds, not {tcol.dtype}")
    if tcol.dtype.kind == "u" and tcol.dtype.itemsize >= 8:
        bad = np.flatnonzero(tcol > np.iinfo(np.int64).max)
        if bad.size:
            i = int(bad[0])
            raise ConversionError(f"t = {int(tcol[i])} does not fit int64", i)
    out["t"] = tcol
    pcol = arr[fm["p"]]
    if pcol.dtype.kind not in "uib":
        raise ConversionError(f"field {fm['p']!r} must be bool or integer, not {pcol.dtype}")
    out["p"] = pcol > 0
    return out
