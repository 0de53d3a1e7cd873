"""Typed errors of the pose package."""

from __future__ import annotations

from npulse.protocol.errors import NpulseError


class PoseError(NpulseError):
    """Bad input to pose estimation (a camera file, a layout that does not fit the codebook, ...)."""


class LayoutError(PoseError):
    """A layout file is malformed. ``str()`` is ``FILE:LINE: message`` (LINE is 1-based)."""

    def __init__(self, path: str, line: int | None, message: str):
        self.path = str(path)
        self.line = line
        self.message = message
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: {message}")
