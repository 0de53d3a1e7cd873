"""ROS 2 bags (``.db3`` / ``.mcap``, or the bag folder) of event-camera messages, read and written
with the ``rosbags`` package (no ROS install; the message types are registered from their ``.msg``
definitions below).

Read (``RosbagSource``): the messages of one topic, in bag order, one chunk of events per message:

- ``event_camera_msgs/msg/EventPacket`` with ``encoding`` ``evt3`` or ``evt2``: ``events`` holds
  the camera's raw little-endian words (``is_bigendian`` must be false). The words of consecutive
  packets form one stream (the decoder state carries over, as the ROS driver cuts USB buffers
  anywhere), so times are the sensor's µs, exactly as in a RAW file. Other encodings are refused.
- ``dvs_msgs/msg/EventArray``: each ``Event`` (x, y, ts, polarity); ts (sec, nanosec) -> µs,
  rounded down.

Geometry: the first message's ``width`` x ``height``. Without ``--topic`` the bag must have exactly
one topic of these types. Anomalies of the word decoder are counted in ``meta['anomalies']``.

Write (``write_bag``): events -> EventPacket (evt3/evt2, one message per ``packet_us`` of event
time; ``header.stamp`` = the first event's time, ``time_base`` = the same in ns) or EventArray.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from npulse.host.events.dtype import EVENT_DTYPE, make_events
from npulse.host.events.meta import new_meta

from .errors import SourceError, SourceUnavailableError
from .packets import packets as _packets
from .words import WordDecoder, WordEncoder

EVENT_PACKET = "event_camera_msgs/msg/EventPacket"
EVENT_ARRAY = "dvs_msgs/msg/EventArray"
DVS_EVENT = "dvs_msgs/msg/Event"
EVENT_PACKET_MSG = """std_msgs/Header header
uint32 height
uint32 width
uint64 seq
uint64 time_base
string encoding
bool is_bigendian
uint8[] events
"""
DVS_EVENT_MSG = """uint16 x
uint16 y
builtin_interfaces/Time ts
bool polarity
"""
EVENT_ARRAY_MSG = """std_msgs/Header header
uint32 height
uint32 width
dvs_msgs/Event[] events
"""
MSGTYPES = (EVENT_PACKET, EVENT_ARRAY)
ENCODINGS = ("evt3", "evt2", "dvs")
STORAGES = ("mcap", "sqlite3")


def typestore():
    """A ROS 2 Humble typestore with the two event message packages registered."""
    try:
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    except ImportError:
        raise SourceUnavailableError("ROS 2 bags need the 'rosbags' package (pip install 'npulse[live]')") from None
    ts = get_typestore(Stores.ROS2_HUMBLE)
    add = {}
    add.update(get_types_from_msg(EVENT_PACKET_MSG, EVENT_PACKET))
    add.update(get_types_from_msg(DVS_EVENT_MSG, DVS_EVENT))
    add.update(get_types_from_msg(EVENT_ARRAY_MSG, EVENT_ARRAY))
    ts.register(add)
    return ts


def is_bag(path: str) -> bool:
    p = Path(path)
    if p.suffix.lower() in (".db3", ".mcap"):
        return True
    return p.is_dir() and (p / "metadata.yaml").is_file()


def _bag_path(path: str) -> Path:
    p = Path(path)
    if p.is_file() and (p.parent / "metadata.yaml").is_file():
        return p.parent  # a storage file inside a bag folder: open the folder
    return p


class RosbagSource:
    """Iterate the event chunks of one topic of a ROS 2 bag (see the module docstring)."""

    live = False

    def __init__(self, path: str, topic: str | None = None):
        ts = typestore()
        from rosbags.highlevel import AnyReader

        self.path = os.fspath(path)
        try:
            self.reader = AnyReader([_bag_path(self.path)], default_typestore=ts)
            self.reader.open()
        except Exception as exc:  # rosbags raises its own error types
            raise SourceError(f"{self.path}: cannot open ROS 2 bag: {exc}") from None
        conns = [c for c in self.reader.connections if c.msgtype in MSGTYPES]
        if topic is not None:
            conns = [c for c in conns if c.topic == topic]
            if not conns:
                known = ", ".join(f"{c.topic} ({c.msgtype})" for c in self.reader.connections) or "none"
                self.reader.close()
                raise SourceError(f"{self.path}: no event topic {topic!r} (topics: {known})")
        topics = sorted({c.topic for c in conns})
        if len(topics) != 1:
            self.reader.close()
            raise SourceError(f"{self.path}: {'no' if not topics else 'several'} event topics "
                              f"({', '.join(topics) or 'none of ' + ', '.join(MSGTYPES)}); pass --topic")
        self.topic = topics[0]
        self.msgtype = conns[0].msgtype
        self.conns = conns
        self.meta = new_meta(self.path, "rosbag2", f"ROS 2 bag ({self.msgtype} on {self.topic})",
                             anomalies=("unknown_word", "orphan_event", "out_of_range", "time_backwards",
                                        "bad_encoding", "truncated_tail_bytes"))
        self.meta.update({"topic": self.topic, "msgtype": self.msgtype, "messages": 0, "encoding": None})
        self.decoder: WordDecoder | None = None
        self._it = self._chunks()

    def _chunks(self):
        for conn, _t, raw in self.reader.messages(connections=self.conns):
            msg = self.reader.deserialize(raw, conn.msgtype)
            i = self.meta["messages"]
            self.meta["messages"] += 1
            if self.meta["geometry"] is None and msg.width and msg.height:
                self.meta["geometry"] = [int(msg.width), int(msg.height)]
                self.meta["geometry_source"] = "header"
            if conn.msgtype == EVENT_PACKET:
                ev = self._packet(msg, i)
            else:
                ev = self._array(msg)
            self.meta["n_events"] += len(ev)
            if len(ev):
                yield ev
        self.meta["complete"] = True

    def _packet(self, msg, index: int) -> np.ndarray:
        enc = str(msg.encoding).lower()
        if self.meta["encoding"] is None and enc in ("evt3", "evt2"):
            self.meta["encoding"] = enc  # the first supported packet fixes the stream's encoding
        if enc not in ("evt3", "evt2") or msg.is_bigendian or enc != self.meta["encoding"]:
            self.meta["anomalies"]["bad_encoding"] += 1  # counted and skipped (documented policy)
            if self.meta["first_anomaly_offset"] is None:
                self.meta["first_anomaly_offset"] = index  # message index, not bytes
                self.meta["first_anomaly_message"] = index
            return np.empty(0, dtype=EVENT_DTYPE)
        if self.decoder is None:
            self.decoder = WordDecoder(enc)
        ev = self.decoder.feed(np.asarray(msg.events, dtype=np.uint8).tobytes())
        for k, v in self.decoder.anomalies.items():
            self.meta["anomalies"][k] = v
        for k, v in self.decoder.skipped.items():
            self.meta["skipped"][k] = v
        return ev

    @staticmethod
    def _array(msg) -> np.ndarray:
        evs = msg.events
        n = len(evs)
        if not n:
            return np.empty(0, dtype=EVENT_DTYPE)
        x = np.fromiter((e.x for e in evs), np.int64, n)
        y = np.fromiter((e.y for e in evs), np.int64, n)
        t = np.fromiter((e.ts.sec * 1_000_000 + e.ts.nanosec // 1000 for e in evs), np.int64, n)
        p = np.fromiter((1 if e.polarity else 0 for e in evs), np.int64, n)
        return make_events(x, y, t, p)

    def __iter__(self):
        return self

    def __next__(self) -> np.ndarray:
        return next(self._it)

    def close(self) -> None:
        try:
            self.reader.close()
        except Exception:
            pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def write_bag(path, chunks, topic: str, geometry: tuple[int, int], encoding: str = "evt3",
              storage: str = "mcap", packet_us: int = 1000, frame_id: str = "camera") -> dict:
    """Write event chunks (sorted) to a new ROS 2 bag folder ``path``; returns counts."""
    if encoding not in ENCODINGS:
        raise SourceError(f"--encoding must be one of {', '.join(ENCODINGS)}, not {encoding!r}")
    if storage not in STORAGES:
        raise SourceError(f"--storage must be one of {', '.join(STORAGES)}, not {storage!r}")
    if packet_us <= 0:
        raise SourceError("--packet-us must be > 0")
    ts = typestore()
    from rosbags.rosbag2 import StoragePlugin, Writer

    path = Path(path)
    if path.exists():
        raise SourceError(f"{path}: exists (a bag is a new folder)")
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    msgtype = EVENT_ARRAY if encoding == "dvs" else EVENT_PACKET
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    counts = {"messages": 0, "events": 0, "topic": topic, "msgtype": msgtype, "encoding": encoding,
              "storage": storage, "packet_us": packet_us}
    enc = WordEncoder(encoding) if encoding != "dvs" else None
    w, h = (int(v) for v in geometry)

    def stamp(t_us: int):
        return Time(sec=int(t_us // 1_000_000), nanosec=int(t_us % 1_000_000) * 1000)

    writer = Writer(path, version=9, storage_plugin=plugin)
    try:
        writer.open()
    except Exception as exc:
        raise SourceError(f"{path}: cannot write ROS 2 bag: {exc}") from None
    try:
        conn = writer.add_connection(topic, msgtype, typestore=ts)
        for part in _packets(chunks, packet_us):
            t0 = int(part["t"][0])
            header = Header(stamp=stamp(t0), frame_id=frame_id)
            if enc is not None:
                data = np.frombuffer(enc.encode(part), dtype=np.uint8)
                msg = ts.types[EVENT_PACKET](header=header, height=h, width=w, seq=counts["messages"],
                                             time_base=t0 * 1000, encoding=encoding, is_bigendian=False,
                                             events=data)
            else:
                E = ts.types[DVS_EVENT]
                evs = [E(x=int(a), y=int(b), ts=stamp(int(c)), polarity=bool(d))
                       for a, b, c, d in zip(part["x"], part["y"], part["t"], part["p"])]
                msg = ts.types[EVENT_ARRAY](header=header, height=h, width=w, events=evs)
            writer.write(conn, t0 * 1000, ts.serialize_cdr(msg, msgtype))
            counts["messages"] += 1
            counts["events"] += len(part)
    finally:
        writer.close()
    return counts

