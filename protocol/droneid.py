"""The transmitter-ID header (SPEC.md, Sect. 1, "Transmitter ID"): which drone sent a copy.

Rule: a codebook with ``link.drone_ids: D`` starts every copy of every message with one header
symbol of ``d`` pulses, 1 <= d <= D, where d is the transmitter's ID (the drone). The count is read
positionally ("the first symbol of the copy"); it names no codebook symbol. The header needs the
checked framing (``link.check_modulus: q``, D < q): the check covers it as data symbol 1 (weight 2),
so one pulse gained or lost in the header, or the header exchanged with another symbol, is
detected like any other single error (protocol/check.py). Units: pulse counts.
"""

from __future__ import annotations

from typing import Sequence

from .errors import EncodeError


def validation_problem(link, symbols: Sequence) -> str | None:
    """Why ``link.drone_ids`` cannot be used with this link and alphabet (None: it can)."""
    D, q = link.drone_ids, link.check_modulus
    if q is None:
        return (f"link.drone_ids {D} needs link.check_modulus: without the check one miscounted header "
                "pulse would name another drone")
    if D >= q:
        return (f"link.drone_ids {D} must be < link.check_modulus {q}, or a header exchanged with another "
                "symbol could pass the check")
    if D > max(s.pulses for s in symbols):
        return f"link.drone_ids {D} exceeds the largest pulse count: a header would not fit a fixed N-pulse frame"
    return None


def header_counts(link, drone: int | None) -> list[int]:
    """The header pulse counts of one copy: ``[drone]`` with drone IDs, ``[]`` without."""
    D = link.drone_ids
    if D is None:
        if drone is not None:
            raise EncodeError(f"drone ID {drone} given, but the codebook has no transmitter ID (link.drone_ids)")
        return []
    if drone is None:
        raise EncodeError(f"the codebook carries a transmitter ID (link.drone_ids: {D}): give the drone ID 1..{D}")
    if isinstance(drone, bool) or not isinstance(drone, int) or not 1 <= drone <= D:
        raise EncodeError(f"drone ID must be an integer in 1..{D}, got {drone!r}")
    return [drone]


def split_header(link, data: list[int], reasons: list[str]) -> tuple[int | None, list[int]]:
    """(drone, the message's own counts) of a copy whose check symbol is already stripped; a copy
    without a valid header gets a reason in ``reasons`` (it is then ``invalid``) and drone None."""
    D = link.drone_ids
    if D is None:
        return None, data
    if len(data) < 2:
        reasons.append(f"{len(data)} symbol(s) before the check: a copy has the drone ID and at least one symbol")
        return None, data[1:]
    d = int(data[0])
    if not 1 <= d <= D:
        reasons.append(f"drone ID header has {d} pulses, outside 1..{D}")
        return None, data[1:]
    return d, data[1:]
