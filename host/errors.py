"""Typed errors of the host commands that have no subsystem of their own (the CLI maps them to
``npulse: error: ...`` on stderr and exit status 1)."""

from __future__ import annotations

from npulse.protocol.errors import NpulseError


class DemoError(NpulseError):
    """``npulse demo`` cannot run with these arguments."""


class OutputPathError(NpulseError):
    """An output file cannot be written where a flag says (its folder is missing or not writable)."""
