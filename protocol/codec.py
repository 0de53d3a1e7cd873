"""Runtime base of the generated codec classes (``protocol/generated/*.py``).

A generated class holds the codebook as literal tables; this base turns them into a
``Codebook`` and offers the encode/decode entry points, so code that imports a generated codec
needs no YAML parser at run time.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Sequence

from . import decoder, messages, timeline
from .auth import AuthParams
from .codebook import Codebook, Link, Sensor, Symbol


class GeneratedCodec:
    NAME: str = ""
    SOURCE: str = ""
    FINGERPRINT: str = ""
    DESCRIPTION: str = ""
    MODES: tuple[int, ...] = ()
    LINK: dict = {}
    SENSORS: tuple = ()
    AXES: tuple = ()
    SYMBOLS: tuple = ()
    DRONE_IDS: int | None = None  # D of the transmitter-ID header (generated only where the codebook has one)

    @classmethod
    def codebook(cls) -> Codebook:
        return _build(cls)

    @classmethod
    def pulses(cls, name: str) -> int:
        return cls.codebook().symbol(name).pulses

    @classmethod
    def symbol_for_pulses(cls, count: int) -> str | None:
        s = cls.codebook().by_pulses.get(count)
        return s.name if s else None

    @classmethod
    def mode1_value(cls, sensor, axis, value: float, saturate: bool = False) -> messages.Transmission:
        return messages.mode1_value(cls.codebook(), sensor, axis, value, saturate)

    @classmethod
    def mode2_values(cls, sensor, values, saturate: bool = False) -> messages.Transmission:
        return messages.mode2_values(cls.codebook(), sensor, values, saturate)

    @classmethod
    def mode3_ids(cls) -> messages.Transmission:
        return messages.mode3_ids(cls.codebook())

    @classmethod
    def timeline(cls, transmissions: Sequence[messages.Transmission], scheme: str = "dynamic") -> timeline.Timeline:
        return timeline.build_timeline(cls.codebook(), transmissions, scheme)

    @classmethod
    def decode(cls, edges, scheme: str = "dynamic", end_us: int | None = None) -> decoder.DecodeResult:
        return decoder.decode_edges(cls.codebook(), edges, scheme, end_us)


@lru_cache(maxsize=None)
def _build(cls: type[GeneratedCodec]) -> Codebook:
    cb = Codebook(
        cls.NAME,
        Link(**{k: AuthParams(**v) if k == "auth" else v for k, v in cls.LINK.items()}),
        tuple(Symbol(*s) for s in cls.SYMBOLS),
        tuple(Sensor(c, n, u, tuple(ch)) for c, n, u, ch in cls.SENSORS),
        tuple(cls.AXES),
        tuple(cls.MODES),
        cls.DESCRIPTION,
        source=cls.SOURCE,
    )
    if cb.fingerprint != cls.FINGERPRINT:
        raise RuntimeError(f"generated codec {cls.__name__} is corrupt: fingerprint {cb.fingerprint} != {cls.FINGERPRINT}")
    return cb
