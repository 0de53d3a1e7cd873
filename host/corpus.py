"""Corpora for ``npulse codebook optimize``: what would be sent, as symbol sequences.

A ``.tlog`` corpus is MAVLink telemetry: every mapped field (host/telemetry.py) becomes the mode-1
message ``sensor axis float5``. A text corpus has one message per line: ``SENSOR AXIS VALUE``
(a mode-1 value), a bare number (its float5 digits), or text (a predefined message or letters).
Blank lines and lines starting with ``#`` are skipped. A line that cannot be encoded is an error
naming ``file:line``.
"""

from __future__ import annotations

from pathlib import Path

from npulse.protocol import messages
from npulse.protocol.codebook import Codebook
from npulse.protocol.errors import EncodeError, NpulseError

from .telemetry import tlog_readings


class CorpusError(NpulseError):
    pass


def load_corpus(cb: Codebook, path: str | Path, limit: int | None = None) -> list[tuple[str, ...]]:
    p = Path(path)
    if not p.is_file():
        raise CorpusError(f"{path}: no such corpus file")
    if p.suffix.lower() == ".tlog":
        return tlog_corpus(cb, p, limit)
    return text_corpus(cb, p)


def tlog_corpus(cb: Codebook, path: Path, limit: int | None = None) -> list[tuple[str, ...]]:
    out = []
    for r in tlog_readings(path, limit):
        tr = messages.mode1_value(cb, r.sensor, r.axis, r.value, saturate=True)
        out.append(tr.per_led[0])
    if not out:
        raise CorpusError(f"{path}: no telemetry fields found (types: ATTITUDE, SCALED_IMU, ...)")
    return out


def text_corpus(cb: Codebook, path: Path) -> list[tuple[str, ...]]:
    out = []
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except UnicodeDecodeError as exc:
        raise CorpusError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    for lineno, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        try:
            out.append(_line_symbols(cb, line))
        except EncodeError as exc:
            raise CorpusError(f"{path}:{lineno}: {exc}") from None
    if not out:
        raise CorpusError(f"{path}: corpus has no messages")
    return out


def _line_symbols(cb: Codebook, line: str) -> tuple[str, ...]:
    parts = line.split()
    if len(parts) == 3 and _is_float(parts[2]) and not _is_float(parts[0]):
        return messages.mode1_value(cb, parts[0], parts[1], float(parts[2]), saturate=True).per_led[0]
    if len(parts) == 1 and _is_float(parts[0]):
        return messages.value_symbols(cb, float(parts[0]), saturate=True)
    return messages.spell(cb, line)


def _is_float(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True
