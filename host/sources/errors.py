"""Typed errors of the event sources (``str(err)`` names the source and, where known, the place)."""

from __future__ import annotations

from npulse.protocol.errors import NpulseError


class SourceError(NpulseError):
    """An event source cannot be opened or read as asked (bad spec, missing package, bad bag)."""


class SourceUnavailableError(SourceError):
    """The source needs an optional package that is not installed (the message names it)."""
