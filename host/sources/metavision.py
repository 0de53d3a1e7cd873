"""``metavision:`` (a live Prophesee camera: the first one, ``metavision:SERIAL`` for one by serial)
or ``metavision:FILE.raw`` through OpenEB's Python bindings (``metavision_core``), when importable.

OpenEB is not on PyPI; install it from Prophesee's packages or a source build (it puts
``metavision_core`` on the Python path). ``EventsIterator(input_path=..., delta_t=...)`` yields
numpy arrays with fields ``x, y, p, t`` (t in µs); each becomes one chunk. Geometry from
``get_size()`` (height, width). A camera source is live; a RAW file is not.
"""

from __future__ import annotations

import os

import numpy as np

from npulse.host.events.dtype import make_events
from npulse.host.events.meta import new_meta

from .errors import SourceError, SourceUnavailableError

DELTA_T_US = 1000


def _events_iterator():
    try:
        from metavision_core.event_io import EventsIterator
    except ImportError:
        raise SourceUnavailableError(
            "metavision: needs OpenEB's Python bindings (metavision_core), which are not on PyPI: "
            "install OpenEB and put its Python packages on PYTHONPATH") from None
    return EventsIterator


class MetavisionSource:
    def __init__(self, spec: str, delta_t_us: int = DELTA_T_US):
        EventsIterator = _events_iterator()
        target = spec[len("metavision:"):]
        self.live = not (target and os.path.isfile(target))
        try:
            self.it = EventsIterator(input_path=target, delta_t=delta_t_us)
        except Exception as exc:
            raise SourceError(f"{spec}: cannot open: {exc}") from None
        self.meta = new_meta(spec, "metavision", "OpenEB EventsIterator")
        size = self.it.get_size()
        if size:
            self.meta["geometry"], self.meta["geometry_source"] = [int(size[1]), int(size[0])], "sensor"
        self._gen = iter(self.it)

    def __iter__(self):
        return self

    def __next__(self) -> np.ndarray:
        for a in self._gen:
            if len(a):
                ev = make_events(a["x"], a["y"], a["t"], a["p"])
                self.meta["n_events"] += len(ev)
                return ev
        self.meta["complete"] = True
        raise StopIteration

    def close(self) -> None:
        self._gen = iter(())

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
