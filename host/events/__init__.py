"""Event files: one event dtype, readers (whole-file and streaming), writers, ``npulse info``.

Formats: Prophesee RAW EVT 3.0 and EVT 2.0, Prophesee DAT, iniVation AEDAT 4.0, NPY, CSV
(read); EVT 3.0, EVT 2.0, DAT, NPY, CSV (write). Prophesee HDF5 (ECF) is refused with a reason.
See README.md in this folder for the rules and the bad-input policy.
"""

from .dtype import EVENT_DTYPE, as_events, empty_events, make_events
from .errors import (CorruptFileError, EventFileError, EventValueError, TruncatedFileError,
                     UnsupportedFormatError)
from .evt3write import Evt3Writer
from .open import FORMATS, detect_format, iter_events, read_events, write_events
from .stream import EventStream

__all__ = [
    "EVENT_DTYPE", "as_events", "empty_events", "make_events",
    "EventFileError", "UnsupportedFormatError", "TruncatedFileError", "CorruptFileError",
    "EventValueError", "Evt3Writer", "EventStream", "FORMATS", "detect_format", "iter_events",
    "read_events", "write_events",
]
