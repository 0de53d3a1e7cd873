"""The ``meta`` dict every reader returns beside its events.

Keys (all values JSON-serialisable):

- ``path``: the file; ``format``: short name (``evt3``, ``evt2``, ``dat``, ``aedat4``, ``npy``,
  ``csv``, ``hdf5``); ``format_name``: a readable name.
- ``geometry``: ``[width, height]`` or None; ``geometry_source``: ``"header"`` (stated in the file),
  ``"sensor"`` (derived from the sensor named in the file), ``"inferred"`` (max x + 1, max y + 1 of
  the events read, set once the whole file was read) or None.
- ``header``: the file's own header fields (``KEY: VALUE`` strings), possibly empty.
- ``data_offset``: byte offset of the first event word or record.
- ``skipped``: name -> count of words or records that are valid but carry no CD event (triggers,
  OTHERS/CONTINUED words, other AEDAT streams). Not anomalies.
- ``anomalies``: name -> count of things that are wrong but were skipped or kept by policy (see
  README.md, "Bad input"). ``first_anomaly_offset``: byte offset of the first of them, or None.
- ``n_events``: events returned so far (final once the stream is exhausted); ``complete``: True
  once the whole file was read.
"""

from __future__ import annotations

import os


def new_meta(path, fmt: str, format_name: str, skipped=(), anomalies=()) -> dict:
    return {
        "path": os.fspath(path),
        "format": fmt,
        "format_name": format_name,
        "geometry": None,
        "geometry_source": None,
        "header": {},
        "data_offset": 0,
        "skipped": {k: 0 for k in skipped},
        "anomalies": {k: 0 for k in anomalies},
        "first_anomaly_offset": None,
        "n_events": 0,
        "complete": False,
    }


def note_anomaly(meta: dict, name: str, offset: int, count: int = 1) -> None:
    meta["anomalies"][name] = meta["anomalies"].get(name, 0) + count
    if meta["first_anomaly_offset"] is None or offset < meta["first_anomaly_offset"]:
        meta["first_anomaly_offset"] = int(offset)
