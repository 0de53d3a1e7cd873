"""Typed errors of the simulator (all are ``NpulseError``: the CLI prints them, exit code 1)."""

from __future__ import annotations

from npulse.protocol.errors import NpulseError


class SimError(NpulseError):
    """Bad simulator input (a parameter out of range, an edge list that does not fit the rig)."""


class UnknownScenarioError(SimError):
    def __init__(self, name: str, known: list[str]):
        self.name = name
        self.known = list(known)
        super().__init__(f"unknown scenario {name!r}; known scenarios: {', '.join(self.known)}")


class CalibrationDataError(SimError):
    """The reference measurement CSV is missing or malformed."""
