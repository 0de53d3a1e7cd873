"""Event sources behind one interface: ``open_source(SPEC)`` -> an iterator of event chunks
(``EVENT_DTYPE``, time-ordered) with ``.meta`` (see host/events/meta.py; ``geometry`` is the
camera's ``[width, height]``), ``.live`` and ``close()`` (also a context manager).

SPEC:

- ``-``: EVT 3.0 words on stdin (``fmt='evt2'`` for EVT 2.0), live (stdin.py);
- ``dv://HOST:PORT``: a DV network event stream, live (dv.py: npulse's own reader, dvnet.py; a compressed
  stream through dv-processing's, extra ``live``);
- ``metavision:`` / ``metavision:SERIAL`` / ``metavision:FILE.raw``: OpenEB (metavision.py);
- a ROS 2 bag (``.db3``, ``.mcap``, or a bag folder with ``metadata.yaml``): the ``topic``'s
  event_camera_msgs/EventPacket or dvs_msgs/EventArray messages (rosbag.py; extra ``live``);
- anything else: an event file, as ``npulse.host.events.iter_events`` reads it.

Live sources are read on their own thread into a bounded buffer with a drop-oldest policy
(live.py); ``max_events`` bounds it.
"""

from __future__ import annotations

from .errors import SourceError, SourceUnavailableError
from .live import DEFAULT_MAX_EVENTS, LiveBuffer


def source_kind(spec: str) -> str:
    """``stdin``, ``dv``, ``metavision``, ``rosbag`` or ``file``."""
    from .rosbag import is_bag

    spec = str(spec)
    if spec == "-":
        return "stdin"
    if spec.startswith("dv://"):
        return "dv"
    if spec.startswith("metavision:"):
        return "metavision"
    if is_bag(spec):
        return "rosbag"
    return "file"


def open_source(spec, topic: str | None = None, fmt: str | None = None, chunk_events: int | None = None,
                max_events: int = DEFAULT_MAX_EVENTS, buffered: bool = True, dv_reader: str = "auto"):
    """Open SPEC (see the module docstring). ``buffered=False`` reads a live source on the caller's
    thread (no buffer, no drops: the source's own backpressure applies). ``dv_reader``: which reader
    a ``dv://`` stream gets (dv.DvSource: ``auto``, ``npulse``, ``dv-processing``)."""
    kind = source_kind(spec)
    spec = str(spec)
    if topic is not None and kind != "rosbag":
        raise SourceError(f"{spec}: --topic applies to ROS 2 bags only")
    if kind == "file":
        from npulse.host.events.open import iter_events
        from npulse.host.events.stream import DEFAULT_CHUNK_EVENTS

        src = iter_events(spec, chunk_events=chunk_events or DEFAULT_CHUNK_EVENTS, fmt=fmt)
        src.live = False
        return src
    if fmt is not None and kind != "stdin":
        raise SourceError(f"{spec}: --format applies to event files and stdin only")
    if kind == "rosbag":
        from .rosbag import RosbagSource
        return RosbagSource(spec, topic)
    if kind == "stdin":
        from .stdin import StdinSource
        src = StdinSource(fmt)
    elif kind == "dv":
        from .dv import DvSource
        src = DvSource(spec, reader=dv_reader)
    else:
        from .metavision import MetavisionSource
        src = MetavisionSource(spec)
        if not src.live:
            return src
    return LiveBuffer(src, max_events) if buffered else src


__all__ = ["open_source", "source_kind", "SourceError", "SourceUnavailableError", "LiveBuffer"]
