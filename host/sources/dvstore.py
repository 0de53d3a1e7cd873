"""dv-processing ``EventStore`` objects from npulse event arrays, at numpy speed.

dv-processing 2.1's Python API builds an ``EventStore`` only event by event (``push_back``, about
1.2 µs per event: a 9 s ``uav-mode2`` recording, 112 M events, took 474 s to send). Its C++ AEDAT 4.0
reader builds them natively, so ``StoreMaker`` writes a run of packets as one uncompressed AEDAT 4.0
*segment* file with numpy and reads it back with ``dv.io.MonoCameraRecording``: one ``EventStore``
per packet, in order.

Segment layout (what dv-processing's own ``MonoCameraWriter`` writes, without the data table):
``#!AER-DAT4.0\\r\\n``; a uint32 size and the IOHeader flatbuffer (file identifier ``IOHE``,
compression NONE, dataTablePosition -1, the stream description XML: one ``EVTS`` stream, id 0, with
the geometry); then per packet an int32 stream id (0), a uint32 size and a size-prefixed
``EventPacket`` flatbuffer (identifier ``EVTS``, one vector of 16-byte ``dv::Event`` structs: int64
timestamp µs, int16 x, int16 y, uint8 polarity, 3 pad bytes). npulse ``p > 0`` -> polarity true.

Each store read back is checked against its packet (size, first and last timestamp); a mismatch
raises ``SourceError`` (never a silently altered stream). Segments are cut at ``max_events`` events
or ``max_packets`` packets, whichever comes first, so building one stays short (the sender's pacing
jitter). Each segment is a new temporary file (``/dev/shm`` when writable) removed as soon as it
was read back, so nothing is left behind even when the process is killed between segments.
"""

from __future__ import annotations

import os
import struct
import tempfile

import numpy as np

from .errors import SourceError
from .packets import concat_events

MAGIC = b"#!AER-DAT4.0\r\n"
DV_EVENT = np.dtype({"names": ["timestamp", "x", "y", "polarity"], "formats": ["<i8", "<i2", "<i2", "u1"],
                     "offsets": [0, 8, 10, 12], "itemsize": 16})
# EventPacket flatbuffer before the structs: root uoffset 16, "EVTS", vtable (size 6, table size 8,
# field 0 at +4, pad), table (soffset 8 to the vtable, uoffset 8 to the vector), pad, vector length.
_PACKET_HEAD = struct.Struct("<I4sHHHHiIII")

_XML = ('<dv version="2.0"><node name="outInfo" path="/outInfo/"><node name="0" path="/outInfo/0/">'
        '<attr key="compression" type="string">NONE</attr>'
        '<attr key="originalModuleName" type="string">npulse</attr>'
        '<attr key="originalOutputName" type="string">events</attr>'
        '<attr key="typeDescription" type="string">Array of events (polarity ON/OFF).</attr>'
        '<attr key="typeIdentifier" type="string">EVTS</attr>'
        '<node name="info" path="/outInfo/0/info/">'
        '<attr key="sizeX" type="int">{w}</attr><attr key="sizeY" type="int">{h}</attr>'
        '<attr key="source" type="string">{camera}</attr></node></node></node></dv>')


def io_header(geometry: tuple[int, int], camera: str = "npulse") -> bytes:
    """The file start: magic, uint32 size, IOHeader flatbuffer (compression NONE, no data table)."""
    xml = _XML.format(w=int(geometry[0]), h=int(geometry[1]), camera=camera).encode()
    # root 20 | "IOHE" | vtable at 8: size 10, table size 20, compression absent, dtp +4, info +12
    buf = struct.pack("<I4sHHHHH", 20, b"IOHE", 10, 20, 0, 4, 12) + b"\0\0"
    buf += struct.pack("<iqI", 20 - 8, -1, 4)  # table at 20: soffset, dataTablePosition, string at 36
    buf += struct.pack("<I", len(xml)) + xml + b"\0"
    buf += b"\0" * (-len(buf) % 4)
    return MAGIC + struct.pack("<I", len(buf)) + buf


def packet_head(n: int, stream_id: int = 0) -> bytes:
    """The framing of one AEDAT 4.0 packet of ``n`` events up to its structs: stream id, size, and the
    size-prefixed EventPacket flatbuffer's table and vector length."""
    body = _PACKET_HEAD.size + 16 * n
    return struct.pack("<iII", stream_id, body + 4, body) + _PACKET_HEAD.pack(16, b"EVTS", 6, 8, 4, 0, 8, 8, 0, n)


def dv_events(events: np.ndarray) -> np.ndarray:
    """npulse events as ``dv::Event`` structs (``p > 0`` -> polarity true; pad bytes left as they are)."""
    rec = np.empty(len(events), DV_EVENT)
    rec["timestamp"] = events["t"]
    rec["x"] = events["x"]
    rec["y"] = events["y"]
    np.greater(events["p"], 0, out=rec["polarity"], casting="unsafe")
    return rec


def packet_bytes(events: np.ndarray, stream_id: int = 0) -> bytes:
    """One framed AEDAT 4.0 packet of npulse events."""
    return packet_head(len(events), stream_id) + dv_events(events).tobytes()


class StoreMaker:
    """Turn npulse event packets into dv ``EventStore`` objects through AEDAT 4.0 segment files."""

    def __init__(self, geometry: tuple[int, int], max_events: int = 262_144, max_packets: int = 64):
        import dv_processing as dv

        w, h = int(geometry[0]), int(geometry[1])
        if not (0 < w <= 32768 and 0 < h <= 32768):
            raise SourceError(f"geometry {w}x{h}: dv events hold int16 coordinates")
        self.dv = dv
        self.geometry = (w, h)
        self.header = io_header(self.geometry)
        self.max_events, self.max_packets = int(max_events), int(max_packets)
        self.dir = "/dev/shm" if os.access("/dev/shm", os.W_OK) else tempfile.gettempdir()
        self.last_path: str | None = None
        self.segments = 0

    def _check(self, packets) -> None:
        w, h = self.geometry
        for p in packets:
            if len(p) and (int(p["x"].max()) >= w or int(p["y"].max()) >= h):
                raise SourceError(f"event outside the {w}x{h} geometry")

    def segment(self, packets: list[np.ndarray]) -> list:
        """EventStores for ``packets`` (non-empty, sorted in time), one per packet, checked."""
        self._check(packets)
        rec = dv_events(concat_events(packets))
        view = memoryview(rec).cast("B")
        fd, path = tempfile.mkstemp(prefix="npulse-dv-", suffix=".aedat4", dir=self.dir)
        self.last_path = path
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(self.header)
                at = 0
                for p in packets:
                    f.write(packet_head(len(p)))
                    f.write(view[at: at + 16 * len(p)])
                    at += 16 * len(p)
            reader = self.dv.io.MonoCameraRecording(path)
            stores = []
            while len(stores) < len(packets):
                s = reader.getNextEventBatch()
                if s is None:
                    break
                stores.append(s)
            del reader
        finally:
            os.unlink(path)
        self.segments += 1
        if len(stores) != len(packets):
            raise SourceError(f"dv-processing read {len(stores)} of {len(packets)} packets of a segment back")
        for p, s in zip(packets, stores):
            if (s.size() != len(p) or s.getLowestTime() != int(p["t"][0])
                    or s.getHighestTime() != int(p["t"][-1])):
                raise SourceError("dv-processing read a packet back altered "
                                  f"({s.size()} events, t {s.getLowestTime()}..{s.getHighestTime()}; sent "
                                  f"{len(p)}, t {int(p['t'][0])}..{int(p['t'][-1])})")
        return stores

    def stores(self, packets):
        """Yield ``(packet, store)`` for an iterable of non-empty sorted packets, segment by segment."""
        run, n = [], 0
        for p in packets:
            if run and (n + len(p) > self.max_events or len(run) >= self.max_packets):
                yield from zip(run, self.segment(run))
                run, n = [], 0
            run.append(p)
            n += len(p)
        if run:
            yield from zip(run, self.segment(run))

    def close(self) -> None:
        """Nothing to remove (each segment file is gone once read); kept for the ``with`` form."""

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
