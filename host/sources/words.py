"""EVT 2.0 / EVT 3.0 words as a byte stream (stdin, ROS EventPacket payloads), both directions.

``WordDecoder(fmt)``: ``feed(bytes) -> events``; the decoder state (time, y, vector base) and a
trailing partial word carry over to the next ``feed``, so a word stream cut anywhere (packets,
pipe reads) decodes exactly as the whole stream (the same kernels as the file readers in
host/events). Skipped words and anomalies are counted in ``skipped`` / ``anomalies`` by the
readers' names; ``first_anomaly_word`` is the global word index of the first anomaly (or None).

``WordEncoder(fmt)``: ``encode(events) -> bytes`` with the file writers' kernels, also stateful:
the concatenation of the outputs is one valid word stream. Times must be sorted and below 2^34 µs.
"""

from __future__ import annotations

import numpy as np

from npulse.host.events.dtype import EVENT_DTYPE
from npulse.host.events.errors import EventValueError
from npulse.host.events.rawwords import geometry_record

from .errors import SourceError

FORMATS = ("evt3", "evt2")


def _word_format(fmt: str):
    if fmt == "evt3":
        from npulse.host.events.evt3 import EVT3
        return EVT3
    if fmt == "evt2":
        from npulse.host.events.evt2 import EVT2
        return EVT2
    raise SourceError(f"unsupported event encoding {fmt!r} (supported: {', '.join(FORMATS)})")


class WordDecoder:
    def __init__(self, fmt: str, time_offset: int = 0):
        self.wf = _word_format(fmt)
        self.fmt = fmt
        self.state = self.wf.make_state(int(time_offset))
        self.counts = np.zeros(len(self.wf.skipped) + len(self.wf.anomalies) + 1, dtype=np.int64)
        self.counts[-1] = -1
        self.pending = b""
        self.words = 0  # words decoded so far
        self.geo = geometry_record()  # no geometry checked here (the receiver counts events out of view)

    def feed(self, data: bytes) -> np.ndarray:
        ws = self.wf.word_size
        buf = self.pending + bytes(data) if self.pending else bytes(data)
        usable = len(buf) - len(buf) % ws
        self.pending = buf[usable:]
        words = np.frombuffer(buf, dtype=self.wf.word_dtype, count=usable // ws)
        nw = len(words)
        cap = self.wf.max_per_word * nw + 64
        out = np.empty(cap, dtype=EVENT_DTYPE)
        pos, n = 0, 0
        while pos < nw:
            pos, n = self.wf.kernel(words, pos, self.words, out, n, cap, self.state, self.counts, self.geo)
        self.words += nw
        return out[:n]

    @property
    def skipped(self) -> dict:
        return {k: int(v) for k, v in zip(self.wf.skipped, self.counts)}

    @property
    def anomalies(self) -> dict:
        k = len(self.wf.skipped)
        d = {name: int(v) for name, v in zip(self.wf.anomalies, self.counts[k:])}
        if self.pending:
            d["truncated_tail_bytes"] = len(self.pending)
        return d

    @property
    def first_anomaly_word(self) -> int | None:
        return int(self.counts[-1]) if self.counts[-1] >= 0 else None


class WordEncoder:
    def __init__(self, fmt: str):
        if fmt not in FORMATS:
            raise SourceError(f"unsupported event encoding {fmt!r} (supported: {', '.join(FORMATS)})")
        self.fmt = fmt
        self.last_t: int | None = None
        if fmt == "evt3":
            self.state = np.full(3, -1, dtype=np.int64)
        else:
            self.state = np.full(1, -1, dtype=np.int64)

    def encode(self, events: np.ndarray) -> bytes:
        if not len(events):
            return b""
        t = np.ascontiguousarray(events["t"]).astype(np.int64)
        if int(t[0]) < 0 or int(t[-1]) >= 1 << 34 or np.any(t[1:] < t[:-1]) or \
                (self.last_t is not None and int(t[0]) < self.last_t):
            raise EventValueError("events must be sorted by t, 0 <= t < 2^34 us")
        x = np.ascontiguousarray(events["x"]).astype(np.int64)
        y = np.ascontiguousarray(events["y"]).astype(np.int64)
        p = np.ascontiguousarray(events["p"]).astype(np.int64)
        if int(x.max()) >= 2048 or int(y.max()) >= 2048 or int(x.min()) < 0 or int(y.min()) < 0:
            raise EventValueError("x and y must be in 0..2047 for EVT 2.0 / 3.0")
        self.last_t = int(t[-1])
        if self.fmt == "evt3":
            from npulse.host.events.evt3write import MAX_HIGH_STEP, _ramp_words, encode_evt3
            ramp = _ramp_words(t >> 12, int(self.state[0]), 4095, MAX_HIGH_STEP)
            out = np.empty(4 * len(t) + ramp + 16, dtype=np.uint16)
            nw = encode_evt3(x, y, t, p, out, self.state)
            word = "<u2"
        else:
            from npulse.host.events.evt2write import MAX_HIGH_STEP, encode_evt2
            from npulse.host.events.evt3write import _ramp_words
            ramp = _ramp_words(t >> 6, int(self.state[0]), (1 << 28) - 1, MAX_HIGH_STEP)
            out = np.empty(len(t) + ramp + 16, dtype=np.uint32)
            nw = encode_evt2(x, y, t, p, out, self.state)
            word = "<u4"
        if nw < 0:
            raise AssertionError("encoder output bound exceeded")
        return out[:nw].astype(word, copy=False).tobytes()
