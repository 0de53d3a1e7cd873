"""iniVation AEDAT 4.0 reader (events stream only), decoding packets with the ``aedat`` package.

Layout: ``#!AER-DAT4.0\\r\\n``, a uint32 size and an IOHeader flatbuffer (compression, position of
the file data table, XML description of the streams), then packets until the data table (or the
end of the file): int32 stream id, uint32 size, ``size`` bytes of (possibly LZ4/Zstd-compressed)
flatbuffer. This module walks the packet framing itself first, so that a bad or truncated packet
is reported at its byte offset before ``aedat`` sees it; ``aedat`` then decompresses and decodes.

Policy: only the first stream of type ``events`` is returned (t in µs, Unix time as recorded;
``on`` -> p). Packets of other streams are skipped and their elements counted in
``meta['skipped']`` (``imus``, ``triggers``, ``frames``, ``events_other_streams``). A last packet
cut short by the end of the file is not decoded and is counted as ``truncated_tail_bytes``; any
other framing or decoding failure raises CorruptFileError at the packet's offset.
"""

from __future__ import annotations

import os
import struct

import numpy as np

from .dtype import EVENT_DTYPE, ConversionError, as_events
from .errors import CorruptFileError, EventFileError, TruncatedFileError, UnsupportedFormatError
from .meta import new_meta, note_anomaly
from .stream import (DEFAULT_CHUNK_EVENTS, EventStream, check_chunk_events, finish_whole,
                     rechunk)

MAGIC = b"#!AER-DAT4.0\r\n"
SKIPPED = ("imus", "triggers", "frames", "events_other_streams")


def _u(buf: bytes, fmt: str, off: int):
    if off < 0 or off + struct.calcsize(fmt) > len(buf):
        raise ValueError("flatbuffer offset out of range")
    return struct.unpack_from(fmt, buf, off)[0]


class HeaderFault(ValueError):
    """A fault in the IOHeader at byte ``at`` of the header."""

    def __init__(self, message: str, at: int = 0):
        super().__init__(message)
        self.at = at


def _io_header(buf: bytes) -> tuple[int, int]:
    """(compression, dataTablePosition) from an IOHeader flatbuffer (-1 when absent), after checking
    the whole header as ``aedat`` will read it: the infoNode string (field 2) in range, valid UTF-8
    and well-formed XML. ``aedat`` itself aborts the process (a Rust panic across the FFI boundary,
    SIGABRT) on a description that is not UTF-8, so a bad header must never reach it.
    ValueError naming what is wrong."""
    table = _u(buf, "<I", 0)
    vtable = table - _u(buf, "<i", table)
    vsize = _u(buf, "<H", vtable)

    def field(i):
        if 4 + 2 * i + 2 > vsize:
            return 0
        return _u(buf, "<H", vtable + 4 + 2 * i)

    o = field(0)
    compression = _u(buf, "<i", table + o) if o else 0
    o = field(1)
    dtp = _u(buf, "<q", table + o) if o else -1
    o = field(2)
    if not o:
        raise ValueError("no stream description (infoNode)")
    s_at = table + o + _u(buf, "<I", table + o)
    n = _u(buf, "<I", s_at)
    if s_at + 4 + n > len(buf):
        raise ValueError(f"stream description of {n} bytes runs past the header")
    raw = bytes(buf[s_at + 4: s_at + 4 + n])
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise HeaderFault("stream description is not UTF-8", s_at + 4 + e.start) from None
    import xml.etree.ElementTree as ET

    try:
        ET.fromstring(text)
    except ET.ParseError as e:
        raise ValueError(f"stream description is not well-formed XML ({e})") from None
    return compression, dtp


def _walk(path: str):
    """Return (packets [(offset, stream_id, size)], header_end, tail_bytes, compression)."""
    size = os.path.getsize(path)
    with open(path, "rb") as f:
        head = f.read(len(MAGIC) + 4)
        if not head.startswith(MAGIC):
            if head.startswith(b"#!AER-DAT"):
                raise UnsupportedFormatError(path, 0, f"AEDAT version {head[9:12]!r} not supported")
            raise UnsupportedFormatError(path, 0, "not an AEDAT 4.0 file")
        if len(head) < len(MAGIC) + 4:
            raise TruncatedFileError(path, len(head), "AEDAT 4 file ends inside its header size")
        hsize = struct.unpack_from("<I", head, len(MAGIC))[0]
        start = len(MAGIC) + 4
        if start + hsize > size:
            raise TruncatedFileError(path, start, "AEDAT 4 file ends inside its IOHeader")
        try:
            compression, dtp = _io_header(f.read(hsize))
        except (ValueError, struct.error) as e:
            raise CorruptFileError(path, start + getattr(e, "at", 0), f"bad AEDAT 4 IOHeader: {e}") from None
        if compression not in (0, 1, 2, 3, 4):  # none, LZ4, LZ4 high, Zstd, Zstd high
            raise CorruptFileError(path, start, f"bad AEDAT 4 IOHeader: unknown compression {compression}")
        pos = start + hsize
        end = dtp if pos <= dtp <= size else size
        packets = []
        tail = 0
        while pos < end:
            if pos + 8 > end:
                if end < size:
                    raise CorruptFileError(path, pos, "AEDAT 4 packet header runs into data table")
                tail = end - pos
                break
            f.seek(pos)
            sid, psize = struct.unpack("<iI", f.read(8))
            if pos + 8 + psize > end:
                if end < size:
                    raise CorruptFileError(path, pos, "AEDAT 4 packet runs into the data table")
                tail = end - pos
                break
            packets.append((pos, sid, psize))
            pos += 8 + psize
    return packets, start + hsize, tail, compression


def _open(path):
    path = os.fspath(path)
    try:
        import aedat
    except ImportError:  # pragma: no cover - aedat is a dependency
        raise UnsupportedFormatError(path, 0, "reading AEDAT 4 needs the 'aedat' package") from None
    try:
        packets, data_offset, tail, compression = _walk(path)
    except OSError as e:
        raise EventFileError(path, 0, f"cannot open: {e.strerror or e}") from None
    try:
        dec = aedat.Decoder(path)
        streams = dec.id_to_stream()
    except (KeyboardInterrupt, SystemExit):
        raise
    except BaseException as e:  # RuntimeError, or pyo3's PanicException (a BaseException)
        raise CorruptFileError(path, len(MAGIC) + 4, f"AEDAT 4 header: {e}") from None
    ev_ids = sorted(i for i, s in streams.items() if s.get("type") == "events")
    for off, sid, _ in packets:
        if sid not in streams:
            raise CorruptFileError(path, off, f"AEDAT 4 packet of undeclared stream {sid}")
    meta = new_meta(path, "aedat4", "iniVation AEDAT 4.0", SKIPPED, ("truncated_tail_bytes",))
    meta["data_offset"] = data_offset
    meta["header"] = {str(i): dict(s) for i, s in streams.items()}
    meta["header"]["compression"] = compression
    meta["packets"] = len(packets)
    if ev_ids:
        s = streams[ev_ids[0]]
        if s.get("width") and s.get("height"):
            meta["geometry"] = [int(s["width"]), int(s["height"])]
            meta["geometry_source"] = "header"
    if tail:
        note_anomaly(meta, "truncated_tail_bytes", packets_end(packets, data_offset), tail)
    return dec, meta, packets, (ev_ids[0] if ev_ids else None)


def packets_end(packets, data_offset: int) -> int:
    if not packets:
        return data_offset
    off, _, size = packets[-1]
    return off + 8 + size


def _events(dec, meta, packets, ev_id):
    path = meta["path"]
    k = 0
    it = iter(dec)
    while True:
        try:
            pkt = next(it)
        except StopIteration:
            return
        except (KeyboardInterrupt, SystemExit):
            raise
        except BaseException as e:
            if k >= len(packets):  # the truncated tail we already counted
                return
            raise CorruptFileError(path, packets[k][0], f"AEDAT 4 packet: {e}") from None
        if k >= len(packets):
            raise CorruptFileError(path, packets_end(packets, meta["data_offset"]),
                                   "AEDAT 4 decoder found more packets than the framing holds")
        off = packets[k][0]
        k += 1
        sid = pkt.get("stream_id")
        if "events" in pkt:
            arr = pkt["events"]
            if sid != ev_id:
                meta["skipped"]["events_other_streams"] += len(arr)
                continue
            if len(arr) and int(arr["t"].max()) > np.iinfo(np.int64).max:
                raise CorruptFileError(path, off, "AEDAT 4 event time beyond int64")
            try:
                yield as_events(arr)
            except ConversionError as e:
                raise CorruptFileError(path, off, f"AEDAT 4 events: {e}") from None
        elif "imus" in pkt:
            meta["skipped"]["imus"] += len(pkt["imus"])
        elif "triggers" in pkt:
            meta["skipped"]["triggers"] += len(pkt["triggers"])
        else:
            meta["skipped"]["frames"] += 1


def iter_aedat4(path, chunk_events: int = DEFAULT_CHUNK_EVENTS,
                strict: bool = False) -> EventStream:
    """Stream the events of an AEDAT 4 file in chunks of at most ``chunk_events`` events."""
    chunk_events = check_chunk_events(chunk_events)
    dec, meta, packets, ev_id = _open(path)
    return EventStream(meta, rechunk(_events(dec, meta, packets, ev_id), chunk_events),
                       strict=strict)


def read_aedat4(path, strict: bool = False) -> tuple[np.ndarray, dict]:
    """Read all events of an AEDAT 4 file: ``(events, meta)``."""
    dec, meta, packets, ev_id = _open(path)
    parts = list(_events(dec, meta, packets, ev_id))
    ev = np.concatenate(parts) if parts else np.empty(0, dtype=EVENT_DTYPE)
    return finish_whole(meta, ev, strict)
