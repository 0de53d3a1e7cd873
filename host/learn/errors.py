"""Typed errors of the learned detector."""

from __future__ import annotations

from npulse.protocol.errors import NpulseError


class LearnError(NpulseError):
    """Bad input to training or evaluation (unknown scenario list, torch missing, ...)."""


class WeightsError(LearnError):
    """A weights file that cannot be read or does not describe a PointNet detector."""
