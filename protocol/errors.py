"""Typed errors of the protocol layer. Library code raises these; only the CLI maps them to exit codes."""

from __future__ import annotations


class NpulseError(Exception):
    """Base class of every error npulse raises on purpose."""


class CodebookError(NpulseError):
    """A codebook file is malformed. ``str()`` is ``FILE:LINE: message`` (LINE is 1-based)."""

    def __init__(self, path: str, line: int | None, message: str):
        self.path = str(path)
        self.line = line
        self.message = message
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: {message}")


class EncodeError(NpulseError):
    """A message cannot be expressed with this codebook, mode or scheme."""


class Float5RangeError(EncodeError):
    """A value is NaN, infinite, or outside the float5 range (see SPEC.md, Float5)."""


class Float5DecodeError(NpulseError):
    """Five digits that are not a float5 (sign code not 1..4, wrong length, not digits)."""


class TimelineError(NpulseError):
    """Edge lists that are not a valid timeline (unsorted, not alternating)."""


class DecodeArgumentError(NpulseError, ValueError):
    """A decoder called with an argument outside its domain (e.g. ``min_agree`` < 1)."""
