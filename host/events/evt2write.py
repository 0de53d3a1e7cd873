"""Prophesee RAW EVT 2.0 writer (see evt2.py for the word layout).

Header ``% evt 2.0``, ``% format EVT2;height=H;width=W``, ``% geometry WxH``, ``% end``. Events
must be sorted by t, 0 <= x, y < 2048, t >= 0. One CD word per event; EVT_TIME_HIGH whenever
t >> 6 changes, bridging gaps with intermediate TIME_HIGH words of at most 2^27 - 1 steps. A first
event at or past 2^34 µs uses ``% npulse_time_offset_us`` as in the EVT 3.0 writer.
"""

from __future__ import annotations

import os

import numpy as np
from numba import njit

from .dtype import as_events
from .errors import EventFileError
from .evt3write import OFFSET_THRESHOLD, _check_events, _ramp_words, infer_geometry
from .rawheader import TIME_OFFSET_KEY, format_header

MAX_HIGH_STEP = (1 << 27) - 1


@njit(cache=True, nogil=True)
def encode_evt2(x, y, t, p, out, st):
    """Encode sorted events into out (uint32); st = [cur_high] (-1 = unset)."""
    n = x.shape[0]
    cap = out.shape[0]
    cur = st[0]
    nw = 0
    for i in range(n):
        target = t[i] >> 6
        while cur != target:
            if cur < 0:
                new = min(target, (1 << 28) - 1)
            else:
                new = min(target, cur + MAX_HIGH_STEP)
            if nw >= cap:
                return -1
            out[nw] = (0x8 << 28) | (new & 0xFFFFFFF)
            nw += 1
            cur = new
        if nw >= cap:
            return -1
        out[nw] = (p[i] << 28) | ((t[i] & 0x3F) << 22) | (x[i] << 11) | y[i]
        nw += 1
    st[0] = cur
    return nw


def write_evt2(path, events: np.ndarray, geometry: tuple[int, int] | None = None) -> None:
    """Write ``events`` (sorted by t) to an EVT 2.0 RAW file."""
    path = os.fspath(path)
    events = _check_events(events, None, 2048)
    if geometry is None:
        geometry = infer_geometry(as_events(events))
    offset = 0
    if len(events) and int(events["t"][0]) >= OFFSET_THRESHOLD:
        offset = (int(events["t"][0]) >> 24) << 24
    lines = ["evt 2.0"]
    if geometry is not None:
        w, h = geometry
        lines += [f"format EVT2;height={h};width={w}", f"geometry {w}x{h}"]
    lines.append("generator npulse")
    if offset:
        lines.append(f"{TIME_OFFSET_KEY} {offset}")
    t = events["t"] - offset
    st = np.full(1, -1, dtype=np.int64)
    words = np.empty(0, dtype=np.uint32)
    if len(events):
        ramp = _ramp_words(t >> 6, -1, (1 << 28) - 1, MAX_HIGH_STEP)
        out = np.empty(len(events) + ramp + 16, dtype=np.uint32)
        nw = encode_evt2(events["x"].astype(np.int64), events["y"].astype(np.int64),
                         np.ascontiguousarray(t), events["p"].astype(np.int64), out, st)
        if nw < 0:
            raise AssertionError("EVT 2.0 encoder output bound exceeded")
        words = out[:nw]
    try:
        with open(path, "wb") as f:
            f.write(format_header(lines))
            words.astype("<u4", copy=False).tofile(f)
    except OSError as e:
        raise EventFileError(path, 0, f"cannot write: {e.strerror or e}") from None
