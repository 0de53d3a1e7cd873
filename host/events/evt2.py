"""Prophesee RAW EVT 2.0 reader.

EVT 2.0 is a stream of 32-bit little-endian words after the ``%`` header; bits 31..28 give the type:

====== ============= ==========================================================================
type   name          payload
====== ============= ==========================================================================
0x0    CD_OFF        bits 27..22 time low (6 bits), 21..11 x, 10..0 y -> event with p = 0
0x1    CD_ON         same -> event with p = 1
0x8    EVT_TIME_HIGH bits 27..0: time >> 6 (28 bits)
0xA    EXT_TRIGGER   bits 27..22 time low, 12..8 id, 0 value: skipped, counted ``ext_trigger``
0xE    OTHERS        skipped, counted ``others``
0xF    CONTINUED     skipped, counted ``continued``
other  reserved      skipped, counted as the anomaly ``unknown_word``
====== ============= ==========================================================================

Time: t = offset + loops * 2^34 + (TIME_HIGH << 6) + time low, in µs. A TIME_HIGH that goes back
by more than half its 28-bit range is a wrap (loops += 1); a smaller step back is kept and counted
as ``time_backwards``. CD words before the first TIME_HIGH are dropped and counted as
``orphan_event`` (their time is unknown).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .rawwords import WordFormat, iter_raw, read_raw
from .stream import DEFAULT_CHUNK_EVENTS

SKIPPED = ("ext_trigger", "others", "continued")
ANOMALIES = ("unknown_word", "orphan_event", "time_backwards")


def make_state(time_offset: int = 0) -> np.ndarray:
    st = np.zeros(4, dtype=np.int64)  # high, tbase, have_time, offset
    st[1] = time_offset
    st[3] = time_offset
    return st


@njit(cache=True, nogil=True, boundscheck=False)
def decode_evt2(words, pos, word_base, out, n, cap, st, cnt, geo):
    """Decode EVT 2.0 words[pos:] into the records ``out`` (``EVENT_DTYPE``) from n; stop when the
    output is full. ``geo``: the out-of-geometry record, as for ``evt3.decode_evt3``."""
    gw = geo[0]
    gh = geo[1]
    high = st[0]
    tbase = st[1]
    have = st[2]
    nw = words.shape[0]
    i = pos
    while i < nw and n < cap:
        w = np.int64(words[i])
        typ = w >> 28
        if typ <= 1:
            if have:
                x = (w >> 11) & 0x7FF
                y = w & 0x7FF
                out[n].x = x
                out[n].y = y
                out[n].t = tbase + ((w >> 22) & 0x3F)
                out[n].p = typ
                if x >= gw or y >= gh:
                    geo[2] += 1
                    if geo[3] < 0:
                        geo[3] = n
                n += 1
            else:
                cnt[4] += 1
                if cnt[6] < 0:
                    cnt[6] = word_base + i
        elif typ == 0x8:
            h = w & 0xFFFFFFF
            if have:
                if h < high:
                    if high - h > (1 << 27):
                        tbase += 1 << 34
                    else:
                        cnt[5] += 1
                        if cnt[6] < 0:
                            cnt[6] = word_base + i
                tbase += (h - high) << 6
            else:
                tbase = st[3] + (h << 6)
                have = 1
            high = h
        elif typ == 0xA:
            cnt[0] += 1
        elif typ == 0xE:
            cnt[1] += 1
        elif typ == 0xF:
            cnt[2] += 1
        else:
            cnt[3] += 1
            if cnt[6] < 0:
                cnt[6] = word_base + i
        i += 1
    st[0] = high
    st[1] = tbase
    st[2] = have
    return i, n


EVT2 = WordFormat(
    name="evt2",
    format_name="Prophesee RAW EVT 2.0",
    word_dtype="<u4",
    kernel=decode_evt2,
    max_per_word=1,
    skipped=SKIPPED,
    anomalies=ANOMALIES,
    make_state=make_state,
)


def read_evt2(path, strict: bool = False, header=None):
    """Read a whole EVT 2.0 RAW file: ``(events, meta)``."""
    return read_raw(path, EVT2, strict=strict, header=header)


def iter_evt2(path, chunk_events: int = DEFAULT_CHUNK_EVENTS, strict: bool = False, header=None):
    """Stream an EVT 2.0 RAW file: an EventStream of chunks of at most ``chunk_events`` events."""
    return iter_raw(path, EVT2, chunk_events, strict=strict, header=header)
