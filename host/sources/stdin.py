"""``-``: EVT 3.0 (or ``--format evt2``) words on standard input, for pipes from vendor tools.

An optional ``%`` header (as in a RAW file) is read first; when it names an encoding, that one is
used (an explicit ``fmt`` must agree), else EVT 3.0. The words are decoded as they arrive (reads of
at most ``block`` bytes), with the file reader's kernels and counters; end of input ends the source.
"""

from __future__ import annotations

import io
import sys

from npulse.host.events import rawheader
from npulse.host.events.meta import new_meta

from .errors import SourceError
from .words import WordDecoder


class StdinSource:
    live = True

    def __init__(self, fmt: str | None = None, stream=None, block: int = 1 << 16):
        self.f = stream if stream is not None else sys.stdin.buffer
        self.block = block
        head = bytearray()
        while self._peek() == b"%":
            line = self.f.readline(rawheader.MAX_LINE)
            head += line
            if line.strip() == b"% end":
                break
        h = rawheader.read_header(io.BytesIO(bytes(head)), "-")
        enc = rawheader.encoding(h) if head else None
        if enc is not None and fmt is not None and enc != fmt:
            raise SourceError(f"-: header says {enc}, --format says {fmt}")
        enc = enc or fmt or "evt3"
        if enc not in ("evt3", "evt2"):
            raise SourceError(f"-:byte 0: encoding {enc!r} not supported on stdin (evt3, evt2)")
        self.decoder = WordDecoder(enc, rawheader.time_offset(h, "-"))
        name = "Prophesee EVT 3.0 on stdin" if enc == "evt3" else "Prophesee EVT 2.0 on stdin"
        self.meta = new_meta("-", enc, name, self.decoder.wf.skipped,
                             self.decoder.wf.anomalies + ("truncated_tail_bytes",))
        self.meta["header"] = dict(h.fields)
        self.meta["data_offset"] = len(head)
        geo, src = rawheader.geometry(h)
        if geo is not None:
            self.meta["geometry"], self.meta["geometry_source"] = list(geo), src
        self._done = False

    def _peek(self) -> bytes:
        peek = getattr(self.f, "peek", None)
        if peek is None:
            return b""
        return peek(1)[:1]

    def __iter__(self):
        return self

    def __next__(self):
        while not self._done:
            read = getattr(self.f, "read1", self.f.read)
            buf = read(self.block)
            if not buf:
                self._done = True
                break
            ev = self.decoder.feed(buf)
            self._sync()
            if len(ev):
                self.meta["n_events"] += len(ev)
                return ev
        self._sync()
        self.meta["complete"] = True
        raise StopIteration

    def _sync(self) -> None:
        self.meta["skipped"].update(self.decoder.skipped)
        self.meta["anomalies"].update(self.decoder.anomalies)
        w = self.decoder.first_anomaly_word
        if w is not None and self.meta["first_anomaly_offset"] is None:
            self.meta["first_anomaly_offset"] = self.meta["data_offset"] + w * self.decoder.wf.word_size

    def close(self) -> None:
        self._done = True

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
