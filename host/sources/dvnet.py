"""The dv network event stream (AEDAT 4.0 over TCP) spoken with numpy: ``NetServer`` (what ``npulse
replay`` serves by default) and ``NetReader`` (what ``dv://`` reads when the stream is uncompressed).

Wire format (what dv-processing's ``NetworkWriter`` sends; captured on loopback from dv-processing
2.1.1 and read back by its ``NetworkReader`` in tests/live/test_dvnet.py): the server sends, right
after the connection, a uint32 size and the ``IOHeader`` flatbuffer (identifier ``IOHE``: the
compression, and the stream description XML naming each stream's id, type ``EVTS`` for events, and
its ``sizeX``/``sizeY``), then per packet an int32 stream id, a uint32 size and the packet: a
size-prefixed ``EventPacket`` flatbuffer (identifier ``EVTS``, one vector of 16-byte ``dv::Event``
structs: int64 timestamp µs, int16 x, int16 y, uint8 polarity, 3 pad bytes), compressed as a whole
when the header says so. The client sends nothing. The layout is the AEDAT 4.0 file's without the
file magic (dvstore.py writes the same packets).

Why not dv-processing on both ends (issue 16, measured: docs/results/live.md, "npulse's own dv stream
(session 9)"): its Python API builds an
``EventStore`` only by ``push_back`` or through a file round trip, its writer and reader copy each
packet again and its reader is polled; here a packet is one numpy fill into its framed buffer and
one ``sendall`` per receiver, and the reader blocks in ``recv`` (no poll) and hands out a zero-copy
view of the bytes it received. dv-processing's ``NetworkReader`` also drops, silently, packets that
arrived together with the end of the stream (measured: 243 and 289 of 300 when the server closes
right after its last write) and packets its own queue has no room for; this reader loses none: TCP
holds the sender back instead, and npulse's buffer (live.py) counts what it drops.

Compressed streams (LZ4, ZSTD: what a DV server may send) are not decoded here: ``NetReader``
raises ``CompressedStreamError`` after the header and ``dv.DvSource`` then reads the stream with
dv-processing's own ``NetworkReader`` (a second connection).

Bad input: a header or packet that does not parse raises ``SourceError`` naming the byte offset in
the stream; packets of other streams (frames, IMU) are counted (``meta['dv_other_packets']``) and
skipped; a stream cut inside a packet is noted as the anomaly ``truncated_tail_bytes`` at its offset.
"""

from __future__ import annotations

import socket
import struct
import threading
import time
import xml.etree.ElementTree as ET

import numpy as np

from npulse.host.events.dtype import EVENT_DTYPE

from .dvstore import DV_EVENT, MAGIC, _PACKET_HEAD, io_header
from .errors import SourceError

COMPRESSION = {0: "NONE", 1: "LZ4", 2: "LZ4_HIGH", 3: "ZSTD", 4: "ZSTD_HIGH"}
_HEAD = struct.Struct("<iII")  # stream id, packet size, flatbuffer size prefix
_FRAMED_AT = _HEAD.size + _PACKET_HEAD.size  # where the structs of a framed packet start


class CompressedStreamError(SourceError):
    """The stream's packets are compressed (``compression``): read it with dv-processing."""

    def __init__(self, msg: str, compression: str):
        super().__init__(msg)
        self.compression = compression


def stream_header(geometry: tuple[int, int], camera: str = "npulse") -> bytes:
    """What a server sends first: uint32 size and the IOHeader flatbuffer (compression NONE)."""
    return io_header(geometry, camera)[len(MAGIC):]


def framed_packet(events: np.ndarray, stream_id: int = 0) -> bytearray:
    """One packet on the wire (stream id, size, EventPacket) built in one buffer: the header, then
    the ``dv::Event`` structs filled from the npulse events in place (``p > 0`` -> polarity true)."""
    n = len(events)
    body = _PACKET_HEAD.size + 16 * n
    buf = bytearray(_FRAMED_AT + 16 * n)
    _HEAD.pack_into(buf, 0, stream_id, body + 4, body)
    _PACKET_HEAD.pack_into(buf, _HEAD.size, 16, b"EVTS", 6, 8, 4, 0, 8, 8, 0, n)
    rec = np.frombuffer(buf, DV_EVENT, count=n, offset=_FRAMED_AT)
    rec["timestamp"] = events["t"]
    rec["x"] = events["x"]
    rec["y"] = events["y"]
    np.greater(events["p"], 0, out=rec["polarity"], casting="unsafe")
    return buf


def _u32(b, at: int) -> int:
    return int.from_bytes(b[at:at + 4], "little")


def _table(fb, at: int, where: int, ident: bytes) -> tuple[int, int, int]:
    """(table, vtable, vtable size) of the size-prefixed flatbuffer at ``fb[at:]``, checked."""
    if len(fb) < at + 12 or fb[at + 8:at + 12] != ident:
        raise SourceError(f"dv stream byte {where}: not a {ident.decode()} flatbuffer")
    table = at + 4 + _u32(fb, at + 4)
    if table + 4 > len(fb):
        raise SourceError(f"dv stream byte {where}: {ident.decode()} root outside the packet")
    vt = table - int.from_bytes(fb[table:table + 4], "little", signed=True)
    if not at + 4 <= vt <= len(fb) - 4:
        raise SourceError(f"dv stream byte {where}: {ident.decode()} vtable outside the packet")
    return table, vt, int.from_bytes(fb[vt:vt + 2], "little")


def _field(fb, table: int, vt: int, vt_size: int, i: int) -> int:
    """Offset (from the table) of field ``i``, 0 when absent."""
    at = vt + 4 + 2 * i
    return int.from_bytes(fb[at:at + 2], "little") if at + 2 <= vt + vt_size else 0


def parse_header(fb: bytes, where: int = 0) -> dict:
    """The IOHeader flatbuffer (with its uint32 size prefix): compression name and the event
    stream's id, geometry and source name (from the description XML). SourceError when it does
    not parse or names no event stream."""
    table, vt, vts = _table(fb, 0, where, b"IOHE")
    off = _field(fb, table, vt, vts, 0)
    comp = int.from_bytes(fb[table + off:table + off + 4], "little", signed=True) if off else 0
    off = _field(fb, table, vt, vts, 2)
    if not off:
        raise SourceError(f"dv stream byte {where}: the header has no stream description")
    s = table + off + _u32(fb, table + off)
    text = bytes(fb[s + 4:s + 4 + _u32(fb, s)])
    try:
        root = ET.fromstring(text.decode("utf-8", "replace"))
    except ET.ParseError as exc:
        raise SourceError(f"dv stream byte {where}: stream description is not XML: {exc}") from None
    for node in root.iter("node"):
        attrs = {a.get("key"): a.text for a in node.findall("attr")}
        if attrs.get("typeIdentifier") != "EVTS" or not (node.get("name") or "").lstrip("-").isdigit():
            continue
        info = {a.get("key"): a.text for n in node.findall("node") if n.get("name") == "info"
                for a in n.findall("attr")}
        try:
            geo = [int(info["sizeX"]), int(info["sizeY"])]
        except (KeyError, TypeError, ValueError):
            geo = None
        return {"compression": COMPRESSION.get(comp, str(comp)), "stream_id": int(node.get("name")),
                "geometry": geo, "camera": info.get("source") or ""}
    raise SourceError(f"dv stream byte {where}: the stream description names no event (EVTS) stream")


def packet_events(fb, where: int) -> np.ndarray:
    """The ``dv::Event`` structs of one size-prefixed EventPacket flatbuffer (a view, no copy)."""
    table, vt, vts = _table(fb, 0, where, b"EVTS")
    off = _field(fb, table, vt, vts, 0)
    if not off:
        return np.zeros(0, DV_EVENT)
    vec = table + off + _u32(fb, table + off)
    if vec + 4 > len(fb):
        raise SourceError(f"dv stream byte {where}: event vector outside the packet")
    n = _u32(fb, vec)
    if vec + 4 + 16 * n > len(fb):
        raise SourceError(f"dv stream byte {where}: {n} events do not fit the packet ({len(fb)} bytes)")
    return np.frombuffer(fb, DV_EVENT, count=n, offset=vec + 4)


def to_events(batches: list) -> np.ndarray:
    """``dv::Event`` struct arrays (in order) as one npulse event array (one allocation, a pass per field)."""
    ev = np.empty(sum(len(a) for a in batches), dtype=EVENT_DTYPE)
    at = 0
    for a in batches:
        k = len(a)
        part = ev[at:at + k]
        part["x"] = a["x"]
        part["y"] = a["y"]
        part["t"] = a["timestamp"]
        part["p"] = a["polarity"]
        at += k
    return ev


class NetReader:
    """A dv network event stream read from a TCP socket (uncompressed; see the module docstring).
    ``next_packet()`` blocks until the next non-empty event packet (``dv::Event`` structs) and
    raises StopIteration at the end of the stream."""

    def __init__(self, host: str, port: int, timeout_s: float = 10.0):
        try:
            self.sock = socket.create_connection((host, port), timeout=timeout_s)
        except OSError as exc:
            raise SourceError(f"dv://{host}:{port}: cannot connect: {exc}") from None
        self.sock.settimeout(None)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        self.f = self.sock.makefile("rb", buffering=1 << 16)
        self.offset = 0
        self.tail_bytes = 0  # bytes of a packet cut off by the end of the stream
        self.other_packets = 0
        self.closed = False
        size = self._read(4)
        if size is None or len(size) < 4:
            raise SourceError(f"dv://{host}:{port}: the stream ended before its header")
        body = self._read(_u32(size, 0))
        if body is None:
            raise SourceError(f"dv://{host}:{port}: the stream ended inside its header (byte 4)")
        self.header = parse_header(size + body, 0)
        if self.header["compression"] != "NONE":
            self.close()
            raise CompressedStreamError(f"dv://{host}:{port}: {self.header['compression']}-compressed stream",
                                        self.header["compression"])

    def _read(self, n: int) -> bytes | None:
        """Exactly ``n`` bytes, or None at a clean end of the stream (a cut is counted in ``tail_bytes``)."""
        try:
            b = self.f.read(n)
        except (OSError, ValueError):  # closed under us, or reset
            b = b""
        if len(b) < n:
            self.tail_bytes += len(b)
            return None
        self.offset += n
        return b

    def next_packet(self) -> np.ndarray:
        while not self.closed:
            at = self.offset
            head = self._read(8)
            if head is None:
                break
            sid, size = struct.unpack("<iI", head)
            body = self._read(size)
            if body is None:
                break
            if sid != self.header["stream_id"]:
                self.other_packets += 1
                continue
            ev = packet_events(body, at + 8)
            if len(ev):
                return ev
        raise StopIteration

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        try:
            self.sock.shutdown(socket.SHUT_RDWR)  # wakes a reader blocked in recv
        except OSError:
            pass
        self.sock.close()


class NetServer:
    """A dv network event stream server on HOST:PORT (uncompressed), with the interface of
    ``dv.DvServer``: ``clients()``, ``write(packet, n)``, ``drain()``, ``finish()``, ``close()``.
    ``write`` sends one framed packet (``framed_packet``) to every connected receiver with a
    blocking ``sendall``: a slow receiver holds the sender back (TCP), nothing is dropped here.
    A receiver that connects later gets the header, then the packets from then on; one that
    disconnects, or takes none of a packet for ``send_timeout_s`` (a stalled receiver must not hang
    the sender), is closed and dropped from the list (``lost_clients``)."""

    def __init__(self, host: str, port: int, geometry: tuple[int, int], camera: str = "npulse",
                 send_timeout_s: float = 30.0):
        self.header = stream_header(geometry, camera)
        self.geometry = (int(geometry[0]), int(geometry[1]))
        self.port = int(port)
        self.send_timeout_s = float(send_timeout_s)
        self.ls = socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_STREAM)
        self.ls.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self.ls.bind((host, self.port))
            self.ls.listen(16)
        except OSError as exc:
            self.ls.close()
            raise SourceError(f"dv://{host}:{port}: cannot listen: {exc}") from None
        self.conns: list[socket.socket] = []
        self.lock = threading.Lock()
        self.lost_clients = 0
        self.sent_events = self.sent_batches = 0
        self.max_queued = 0  # nothing queued: sends are synchronous
        self._stop = False
        self.thread = threading.Thread(target=self._accept, name="npulse-dv-accept", daemon=True)
        self.thread.start()

    def _accept(self) -> None:
        while not self._stop:
            try:
                c, _ = self.ls.accept()
            except OSError:
                return
            c.settimeout(self.send_timeout_s)
            c.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            c.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 4 << 20)
            with self.lock:  # the header goes out before any packet reaches this receiver
                try:
                    c.sendall(self.header)
                except OSError:
                    self.lost_clients += 1
                    c.close()
                    continue
                self.conns.append(c)

    def clients(self) -> int:
        with self.lock:
            return len(self.conns)

    def packer(self) -> "FramePacker":
        return FramePacker(self.geometry)

    def write(self, packet, n_events: int) -> None:
        with self.lock:
            for c in list(self.conns):
                try:
                    c.sendall(packet)
                except OSError:  # gone, reset, or stalled for send_timeout_s (socket.timeout)
                    self.conns.remove(c)
                    self.lost_clients += 1
                    c.close()
        self.sent_events += n_events
        self.sent_batches += 1

    def drain(self, timeout_s: float = 10.0) -> bool:
        """Nothing is queued in this process (``write`` returns once the kernel has the bytes)."""
        return True

    def finish(self, timeout_s: float = 10.0, settle_s: float = 0.1) -> bool:
        """Wait until every byte was acknowledged by the receivers (Linux ``/proc/net/tcp`` tx_queue
        0, for ``settle_s`` on end: dv-processing's reader drops packets that arrive together with
        the end of the stream), then shut the connections down for writing (FIN after the data)."""
        from .dv import wait_acknowledged

        ok = wait_acknowledged(self.port, timeout_s, settle_s) is not None
        with self.lock:
            for c in self.conns:
                try:
                    c.shutdown(socket.SHUT_WR)
                except OSError:
                    pass
        return ok

    def close(self) -> None:
        self._stop = True
        try:
            self.ls.close()
        except OSError:
            pass
        with self.lock:
            for c in self.conns:
                c.close()
            self.conns = []


class FramePacker:
    """``dvstore.StoreMaker``'s interface for ``NetServer``: each packet as its framed bytes."""

    segments = 0

    def __init__(self, geometry: tuple[int, int]):
        w, h = int(geometry[0]), int(geometry[1])
        if not (0 < w <= 32768 and 0 < h <= 32768):
            raise SourceError(f"geometry {w}x{h}: dv events hold int16 coordinates")
        self.geometry = (w, h)

    def stores(self, packets):
        w, h = self.geometry
        for p in packets:
            if len(p) and (int(p["x"].max()) >= w or int(p["y"].max()) >= h):
                raise SourceError(f"event outside the {w}x{h} geometry")
            yield p, framed_packet(p)

    def close(self) -> None:
        """Nothing to release."""
