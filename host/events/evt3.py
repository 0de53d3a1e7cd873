"""Prophesee RAW EVT 3.0 reader.

EVT 3.0 is a stream of 16-bit little-endian words after the ``%`` header. Bits 15..12 give the
word type; the decoder keeps a state (current y, vector base x and polarity, 24-bit time) and
emits CD events:

====== ============ ===========================================================================
type   name         payload (bits 11..0)
====== ============ ===========================================================================
0x0    EVT_ADDR_Y   bit 11 system type (ignored), bits 10..0 y -> current y
0x2    EVT_ADDR_X   bit 11 polarity, bits 10..0 x -> one event (x, y, t, p)
0x3    VECT_BASE_X  bit 11 polarity, bits 10..0 x -> vector base x and vector polarity
0x4    VECT_12      12-bit mask: bit i set -> event at base x + i; then base x += 12
0x5    VECT_8       8-bit mask (bits 7..0), same; then base x += 8
0x6    TIME_LOW     bits 11..0: low 12 bits of the 24-bit time (µs)
0x7    CONTINUED_4  extra data of a previous word: skipped, counted ``continued``
0x8    TIME_HIGH    bits 11..0: high 12 bits of the 24-bit time (low bits kept)
0xA    EXT_TRIGGER  trigger edge: skipped, counted ``ext_trigger``
0xE    OTHERS       extension word: skipped, counted ``others``
0xF    CONTINUED_12 extra data: skipped, counted ``continued``
other  reserved     skipped, counted as the anomaly ``unknown_word``
====== ============ ===========================================================================

Time: t = offset + loops * 2^24 + (TIME_HIGH << 12) + TIME_LOW, in µs. The 12-bit TIME_HIGH
counter wraps every 2^24 µs (16.78 s): a TIME_HIGH that goes back by more than half its range
(2048 steps of 4096 µs) is a wrap (loops += 1); a smaller step back is kept as it is and counted
as the anomaly ``time_backwards``. Repeated TIME_HIGH / TIME_LOW words change nothing. The time is
never inferred from TIME_LOW going down (that is not a wrap: the camera always sends TIME_HIGH).

Events are emitted only once the state they need is known: a TIME_HIGH and an EVT_ADDR_Y (and a
VECT_BASE_X for vectors); earlier CD events are dropped and counted as ``orphan_event``. Vector
events past x = 2047 (the format's 11-bit address space) are dropped and counted as
``out_of_range``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .rawwords import WordFormat, iter_raw, read_raw
from .stream import DEFAULT_CHUNK_EVENTS

SKIPPED = ("ext_trigger", "others", "continued")
ANOMALIES = ("unknown_word", "orphan_event", "out_of_range", "time_backwards")

# state slots
_Y, _BASE, _VPOL, _HIGH, _LOW, _TBASE, _FLAGS, _OFFSET = range(8)
_HAVE_TIME, _HAVE_Y, _HAVE_BASE = 1, 2, 4
MAX_X = 2048


def make_state(time_offset: int = 0) -> np.ndarray:
    st = np.zeros(8, dtype=np.int64)
    st[_TBASE] = time_offset
    st[_OFFSET] = time_offset
    return st


@njit(cache=True, nogil=True, boundscheck=False)
def decode_evt3(words, pos, word_base, out, n, cap, st, cnt, geo):
    """Decode EVT 3.0 words[pos:] into the records ``out`` (``EVENT_DTYPE``) from n; stop when < 12
    slots are free. Each event is written as one record (one base pointer, fixed field offsets):
    ~1 ns per event less than four strided columns on bench-dense's words (issue 17: docs/results/
    measured.md, the branch speed fourth-pass row, 'Measured, not done').
    ``geo`` (``rawwords.geometry_record``): events written with x >= ``geo[0]`` or y >= ``geo[1]``
    are counted in ``geo[2]``, the first one's index in ``out`` kept in ``geo[3]`` (while it is
    < 0): the stream's out-of-geometry count in this pass, not in a pass of its own."""
    gw = geo[0]
    gh = geo[1]
    xlim = min(gw, MAX_X)  # a vector that ends by this and lies on a row < gh needs no per-event test
    y = st[0]
    base = st[1]
    vpol = st[2]
    high = st[3]
    low = st[4]
    tbase = st[5]  # offset + loops * 2^24 + high << 12
    flags = st[6]
    t = tbase + low
    nw = words.shape[0]
    i = pos
    limit = cap - 12
    while i < nw and n <= limit:
        w = np.int64(words[i])
        typ = w >> 12
        if typ == 0x2:  # EVT_ADDR_X
            if flags & 3 == 3:
                x = w & 0x7FF
                out[n].x = x
                out[n].y = y
                out[n].t = t
                out[n].p = (w >> 11) & 1
                if x >= gw or y >= gh:
                    geo[2] += 1
                    if geo[3] < 0:
                        geo[3] = n
                n += 1
            else:
                cnt[4] += 1
                if cnt[7] < 0:
                    cnt[7] = word_base + i
        elif typ == 0x4 or typ == 0x5:  # VECT_12 / VECT_8
            if typ == 0x4:
                m = w & 0xFFF
                width = 12
            else:
                m = w & 0xFF
                width = 8
            if flags == 7:
                if base + width <= xlim and y < gh:
                    for k in range(width):
                        out[n].x = base + k
                        out[n].y = y
                        out[n].t = t
                        out[n].p = vpol
                        n += (m >> k) & 1
                else:
                    for k in range(width):
                        if (m >> k) & 1:
                            if base + k < MAX_X:
                                out[n].x = base + k
                                out[n].y = y
                                out[n].t = t
                                out[n].p = vpol
                                if base + k >= gw or y >= gh:
                                    geo[2] += 1
                                    if geo[3] < 0:
                                        geo[3] = n
                                n += 1
                            else:
                                cnt[5] += 1
                                if cnt[7] < 0:
                                    cnt[7] = word_base + i
            elif m != 0:
                c = 0
                for k in range(width):
                    c += (m >> k) & 1
                cnt[4] += c
                if cnt[7] < 0:
                    cnt[7] = word_base + i
            base += width
        elif typ == 0x6:  # EVT_TIME_LOW
            low = w & 0xFFF
            t = tbase + low
        elif typ == 0x0:  # EVT_ADDR_Y
            y = w & 0x7FF
            flags |= 2
            if flags & 1 and i + 1 < nw:
                # the usual pair, a row and one event on it (ADDR_Y, ADDR_X: 94 % of bench-dense's words),
                # decoded in one pass of the loop: 8.4 -> 6.6 ns per event there (commit d5f1164; issue 17's
                # record, docs/results/measured.md, branch filterfast row: 8.83 -> 6.29-6.33 with the records)
                w2 = np.int64(words[i + 1])
                if w2 >> 12 == 0x2:
                    x = w2 & 0x7FF
                    out[n].x = x
                    out[n].y = y
                    out[n].t = t
                    out[n].p = (w2 >> 11) & 1
                    if x >= gw or y >= gh:
                        geo[2] += 1
                        if geo[3] < 0:
                            geo[3] = n
                    n += 1
                    i += 1
        elif typ == 0x3:  # VECT_BASE_X
            base = w & 0x7FF
            vpol = (w >> 11) & 1
            flags |= 4
        elif typ == 0x8:  # EVT_TIME_HIGH
            h = w & 0xFFF
            if flags & 1:
                if h < high:
                    if high - h > 2048:
                        tbase += 1 << 24  # 12-bit counter wrapped
                    else:
                        cnt[6] += 1
                        if cnt[7] < 0:
                            cnt[7] = word_base + i
                tbase += (h - high) << 12
            else:
                tbase = st[7] + (h << 12)
                flags |= 1
            high = h
            t = tbase + low
        elif typ == 0xA:
            cnt[0] += 1
        elif typ == 0xE:
            cnt[1] += 1
        elif typ == 0x7 or typ == 0xF:
            cnt[2] += 1
        else:
            cnt[3] += 1
            if cnt[7] < 0:
                cnt[7] = word_base + i
        i += 1
    st[0] = y
    st[1] = base
    st[2] = vpol
    st[3] = high
    st[4] = low
    st[5] = tbase
    st[6] = flags
    return i, n


EVT3 = WordFormat(
    name="evt3",
    format_name="Prophesee RAW EVT 3.0",
    word_dtype="<u2",
    kernel=decode_evt3,
    max_per_word=12,
    skipped=SKIPPED,
    anomalies=ANOMALIES,
    make_state=make_state,
)


def read_evt3(path, strict: bool = False, header=None):
    """Read a whole EVT 3.0 RAW file: ``(events, meta)``."""
    return read_raw(path, EVT3, strict=strict, header=header)


def iter_evt3(path, chunk_events: int = DEFAULT_CHUNK_EVENTS, strict: bool = False, header=None):
    """Stream an EVT 3.0 RAW file: an EventStream of chunks of at most ``chunk_events`` events."""
    return iter_raw(path, EVT3, chunk_events, strict=strict, header=header)
