"""Typed errors of the event-file layer.

Library code raises these; only CLI code turns them into exit codes. Every error names the file and
the byte offset where the problem was found: ``str(err)`` is ``FILE:byte OFFSET: message``.
"""

from __future__ import annotations

import os

from npulse.protocol.errors import NpulseError


class EventFileError(NpulseError):
    """An event file cannot be read (or written) as asked.

    ``path`` is the file, ``offset`` the byte offset (0-based, from the start of the file) where the
    problem was found, ``message`` what is wrong.
    """

    def __init__(self, path: str | os.PathLike, offset: int, message: str):
        self.path = os.fspath(path)
        self.offset = int(offset)
        self.message = message
        super().__init__(f"{self.path}:byte {self.offset}: {message}")

    def __reduce__(self):  # keep pickling (multiprocessing, pytest-xdist) working
        return (type(self), (self.path, self.offset, self.message))


class UnsupportedFormatError(EventFileError):
    """The file is of a format (or a variant) this layer does not read, or cannot be recognised."""


class TruncatedFileError(EventFileError):
    """The file ends before the structure it announces is complete."""


class CorruptFileError(EventFileError):
    """The file's bytes contradict its format (bad header, impossible value, failed decompression)."""


class EventValueError(NpulseError, ValueError):
    """Events that a writer's target format cannot hold (unsorted time, x or y out of range, ...)."""
