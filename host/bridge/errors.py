"""Typed errors of the bridge (air side) and its host-link client."""

from __future__ import annotations

from npulse.protocol.errors import NpulseError


class BridgeError(NpulseError):
    """Bad bridge input: an unknown field, a MAVLink source that cannot be opened, bad options."""


class FieldSpecError(BridgeError):
    """A ``--fields`` entry that names no known sensor, channel or MAVLink field."""


class LinkError(BridgeError):
    """The host link (serial port to the transmitter) cannot be used as asked."""
