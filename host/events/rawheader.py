"""The ``% `` text header of Prophesee RAW and DAT files.

Rule: the header is the run of lines at the very start of the file that begin with ``%`` (0x25),
each ended by ``\\n``. A line ``% end`` closes the header; without it the header ends at the first
line that does not begin with ``%`` (as Metavision does). Each line is ``% KEY VALUE``: KEY is the
first word, VALUE the rest (may be empty). Later lines override earlier ones with the same KEY.

Geometry (sensor width x height) is taken, in this order, from
``% format EVT3;height=H;width=W``, ``% geometry WxH``, ``% Width W`` / ``% Height H`` (DAT), and
last from the sensor named by ``% sensor_name`` / ``% sensor_generation`` / ``% plugin_name``
(``geometry_source`` is then ``"sensor"``, else ``"header"``).

``% npulse_time_offset_us N`` is npulse's own key: N µs (a multiple of 2^24) are added to every
decoded timestamp. Our EVT 3.0 writer uses it only when the first event is past 2^34 µs, where
encoding the absolute time with TIME_HIGH words alone would cost too many words.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import BinaryIO

from .errors import CorruptFileError

MAX_LINE = 65536  # longest header line accepted, bytes
MAX_LINES = 10000  # most header lines accepted
TIME_OFFSET_KEY = "npulse_time_offset_us"


@dataclass
class RawHeader:
    lines: list[str] = field(default_factory=list)  # header lines, without the leading "%" and space
    fields: dict[str, str] = field(default_factory=dict)  # KEY -> VALUE
    data_offset: int = 0  # byte offset of the first byte after the header
    ended: bool = False  # a "% end" line was seen

    def get(self, key: str, default: str | None = None) -> str | None:
        """Case-insensitive look-up of a KEY."""
        if key in self.fields:
            return self.fields[key]
        low = key.lower()
        for k, v in self.fields.items():
            if k.lower() == low:
                return v
        return default


def read_header(f: BinaryIO, path: str) -> RawHeader:
    """Read the ``%`` header from the current position (the file start); leave ``f`` after it."""
    h = RawHeader()
    pos = f.tell()
    while True:
        first = f.read(1)
        if first != b"%":
            break
        rest = f.readline(MAX_LINE)
        line = first + rest
        if len(rest) >= MAX_LINE and not rest.endswith(b"\n"):
            raise CorruptFileError(path, pos, f"header line longer than {MAX_LINE} bytes")
        if len(h.lines) >= MAX_LINES:
            raise CorruptFileError(path, pos, f"more than {MAX_LINES} header lines")
        text = line[1:].rstrip(b"\r\n").decode("utf-8", errors="replace")
        if text.startswith(" "):
            text = text[1:]
        h.lines.append(text)
        pos += len(line)
        if text.strip() == "end":
            h.ended = True
            break
        key, _, value = text.strip().partition(" ")
        if key:
            h.fields[key] = value.strip()
    f.seek(pos)
    h.data_offset = pos
    return h


def encoding(h: RawHeader) -> str | None:
    """The RAW encoding the header names: ``"evt3"``, ``"evt2"``, ``"evt21"``, another lower-case
    name, or None when it names none."""
    fmt = h.get("format")
    if fmt:
        name = fmt.split(";", 1)[0].strip().lower()
        if name:
            return name
    evt = h.get("evt")
    if evt:
        v = evt.strip()
        return {"3.0": "evt3", "3": "evt3", "2.0": "evt2", "2": "evt2", "2.1": "evt21"}.get(
            v, "evt" + v.replace(".", "")
        )
    return None


def _posint(s: str | None) -> int | None:
    if s is None:
        return None
    s = s.strip()
    if not s.isdigit():
        return None
    v = int(s)
    return v if 0 < v <= 65536 else None


_SENSORS = (  # (substring of a lower-cased sensor/plugin name, (width, height))
    ("imx636", (1280, 720)),
    ("genx320", (320, 320)),
    ("gen41", (1280, 720)),
    ("gen4", (1280, 720)),
    ("evk4", (1280, 720)),
    ("gen31", (640, 480)),
    ("gen3", (640, 480)),
)
_GENERATIONS = {"3.0": (640, 480), "3.1": (640, 480), "4.0": (1280, 720), "4.1": (1280, 720),
                "4.2": (1280, 720)}


def geometry(h: RawHeader) -> tuple[tuple[int, int] | None, str | None]:
    """``((width, height), source)`` from the header, or ``(None, None)``; see the module rule."""
    fmt = h.get("format")
    if fmt:
        kv = {}
        for part in fmt.split(";")[1:]:
            k, _, v = part.partition("=")
            kv[k.strip().lower()] = v
        w, hh = _posint(kv.get("width")), _posint(kv.get("height"))
        if w and hh:
            return (w, hh), "header"
    geo = h.get("geometry")
    if geo:
        m = re.fullmatch(r"\s*(\d+)\s*x\s*(\d+)\s*", geo)
        if m:
            w, hh = _posint(m.group(1)), _posint(m.group(2))
            if w and hh:
                return (w, hh), "header"
    w, hh = _posint(h.get("Width")), _posint(h.get("Height"))
    if w and hh:
        return (w, hh), "header"
    for key in ("sensor_name", "plugin_name"):
        v = (h.get(key) or "").lower()
        for sub, g in _SENSORS:
            if sub in v:
                return g, "sensor"
    for key in ("sensor_generation", "generation"):
        g = _GENERATIONS.get((h.get(key) or "").strip())
        if g:
            return g, "sensor"
    return None, None


def time_offset(h: RawHeader, path: str) -> int:
    """The ``npulse_time_offset_us`` value (0 when absent)."""
    v = h.get(TIME_OFFSET_KEY)
    if v is None:
        return 0
    v = v.strip()
    if not v.isdigit() or int(v) >= 1 << 62:
        raise CorruptFileError(path, 0, f"bad {TIME_OFFSET_KEY} value {v!r}")
    return int(v)


def format_header(lines: list[str]) -> bytes:
    """Encode header lines (without ``%``) as ``% LINE\\n`` ... ``% end\\n``."""
    out = [f"% {ln}\n" for ln in lines if ln.strip() != "end"]
    out.append("% end\n")
    return "".join(out).encode("utf-8")
