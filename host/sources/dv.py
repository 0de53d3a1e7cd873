"""``dv://HOST:PORT``: a dv-processing network event stream (what DV and dv-processing servers send),
and ``serve_events`` to send one.

Read (``DvSource``): an uncompressed stream with npulse's own reader (dvnet.py: blocking reads,
each packet a zero-copy view of the bytes received, no dv-processing needed); a compressed one
(LZ4/ZSTD) with dv-processing's ``NetworkReader`` (optional extra ``live``), polled: ``poll_s``
after a batch, doubling while none comes, up to ``max_poll_s`` (1 ms). Each event batch becomes one
chunk (timestamp µs -> t, polarity -> p); geometry from the stream's header. The source is live: it
ends when the server closes the stream. It is wrapped in a ``LiveBuffer`` by ``open_source``, which
reads the batches as they come (``next_raw``: not converted) and converts them on the consumer's
side (``to_events``: several batches into one array), so a batch that the drop policy drops is
never converted.

Send (``npulse replay FILE --to dv://HOST:PORT``): ``open_server`` gives npulse's own server
(dvnet.NetServer, the default: each packet framed by numpy and sent with one ``sendall`` per
receiver; TCP holds it back, nothing is dropped) or, with ``--writer dv-processing``, a
``NetworkWriter`` (``--compression`` NONE/LZ4/ZSTD...). Events go out in batches of ``batch_us`` of
event time, paced at their own time with ``realtime``. The writer's queue is bounded and silently
drops packets when full, so a batch is queued only while fewer than ``max_queued`` (8) wait.
dv-processing 2.1 has no numpy-to-EventStore constructor (``push_back`` per event: ~1.2 µs each),
so its stores are built by its own AEDAT 4.0 reader from segment files that numpy writes
(``dvstore.StoreMaker``), on a prefetch thread ahead of the paced sends (docs/results/live.md,
"``npulse replay`` at speed").
"""

from __future__ import annotations

import os
import time

import numpy as np

from npulse.host.events.meta import new_meta
from npulse.host.events.readahead import read_ahead

from .errors import SourceError, SourceUnavailableError


def _dv():
    try:
        import dv_processing as dv
    except ImportError:
        raise SourceUnavailableError("dv:// needs the 'dv-processing' package (pip install 'npulse[live]')") from None
    return dv


def parse_dv_url(url: str) -> tuple[str, int]:
    rest = url[len("dv://"):]
    host, sep, port = rest.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise SourceError(f"{url}: expected dv://HOST:PORT")
    return host, int(port)


class DvSource:
    """``dv://HOST:PORT``: npulse's own reader (dvnet.NetReader: blocking, zero-copy, no silent
    drops) for an uncompressed stream; a compressed one (LZ4/ZSTD, as a DV server may send) is read
    with dv-processing's ``NetworkReader`` on a second connection. ``reader``: ``auto`` (that rule),
    ``npulse`` (uncompressed only) or ``dv-processing`` (always its reader); ``meta['dv_reader']``
    names the one used."""

    live = True

    def __init__(self, url: str, poll_s: float = 0.0002, max_poll_s: float = 0.001, reader: str = "auto"):
        from .dvnet import CompressedStreamError, NetReader

        if reader not in ("auto", "npulse", "dv-processing"):
            raise SourceError(f"dv reader {reader!r}: expected auto, npulse or dv-processing")
        self.url = url
        host, port = parse_dv_url(url)
        self.net = None
        self.reader = None
        compression = None
        if reader != "dv-processing":
            try:
                self.net = NetReader(host, port)
            except CompressedStreamError as exc:
                if reader == "npulse":
                    raise SourceError(f"{exc}: npulse's reader takes uncompressed streams only") from None
                compression = exc.compression
        self.poll_s, self.max_poll_s = poll_s, max(poll_s, max_poll_s)
        self._closed = False
        if self.net is not None:
            h = self.net.header
            self.meta = new_meta(url, "dv", f"dv network stream ({h['camera']})")
            if h["geometry"]:
                self.meta["geometry"], self.meta["geometry_source"] = h["geometry"], "header"
            self.meta["dv_reader"], self.meta["dv_compression"] = "npulse", h["compression"]
            return
        dv = _dv()
        try:
            self.reader = dv.io.NetworkReader(host, port)
        except Exception as exc:
            raise SourceError(f"{url}: cannot connect: {exc}") from None
        if not self.reader.isEventStreamAvailable():
            raise SourceError(f"{url}: the server sends no event stream")
        self.meta = new_meta(url, "dv", f"dv-processing network stream ({self.reader.getCameraName()})")
        w, h = self.reader.getEventResolution()
        self.meta["geometry"], self.meta["geometry_source"] = [int(w), int(h)], "header"
        self.meta["dv_reader"] = "dv-processing"
        if compression is not None:
            self.meta["dv_compression"] = compression

    def __iter__(self):
        return self

    def next_raw(self):
        """The next non-empty dv ``EventStore`` as it came (``raw_len`` events; ``to_events`` converts);
        StopIteration at the end of the stream."""
        if self.net is not None:
            try:
                batch = self.net.next_packet()
            except StopIteration:
                self._end_net()
                raise
            self.meta["n_events"] += len(batch)
            return batch
        wait = self.poll_s
        while not self._closed:
            try:
                batch = self.reader.getNextEventBatch()
            except Exception as exc:  # the connection broke
                self.meta["error"] = str(exc)
                break
            if batch is None:
                if not self.reader.isRunning():
                    break
                time.sleep(wait)  # nothing queued yet: wait for the next packet
                wait = min(2 * wait, self.max_poll_s)
                continue
            n = batch.size()
            if not n:
                continue
            self.meta["n_events"] += n
            return batch
        self.meta["complete"] = True
        raise StopIteration

    def _end_net(self) -> None:
        """The end of an npulse-read stream: counts of skipped packets and a cut-off tail."""
        from npulse.host.events.meta import note_anomaly

        if self.net.other_packets:
            self.meta["dv_other_packets"] = self.net.other_packets
        if self.net.tail_bytes:
            note_anomaly(self.meta, "truncated_tail_bytes", self.net.offset, self.net.tail_bytes)
        self.meta["complete"] = True

    @staticmethod
    def raw_len(batch) -> int:
        """Events in a batch: a ``dv::Event`` struct array (npulse's reader) or an ``EventStore``."""
        return len(batch) if isinstance(batch, np.ndarray) else batch.size()

    @staticmethod
    def to_events(batches: list) -> np.ndarray:
        """Batches (in order; struct arrays or dv ``EventStore`` objects) as one npulse event array
        (vectorised, one allocation)."""
        from .dvnet import to_events

        return to_events([b if isinstance(b, np.ndarray) else b.numpy() for b in batches])

    def __next__(self) -> np.ndarray:
        return self.to_events([self.next_raw()])

    def close(self) -> None:
        self._closed = True
        if self.net is not None:
            self.net.close()
        self.reader = None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class DvServer:
    """A dv-processing ``NetworkWriter`` on HOST:PORT sending npulse event chunks."""

    def __init__(self, url: str, geometry: tuple[int, int], camera: str = "npulse", compression: str = "NONE"):
        dv = _dv()
        self.dv = dv
        host, port = parse_dv_url(url)
        stream = dv.io.Stream.EventStream(0, "events", camera, (int(geometry[0]), int(geometry[1])))
        try:
            stream.setCompression(getattr(dv.CompressionType, compression))
        except AttributeError:
            raise SourceError(f"compression {compression!r}: expected one of "
                              f"{', '.join(dv.CompressionType.__members__)}") from None
        try:
            self.writer = dv.io.NetworkWriter(host, port, stream)
        except Exception as exc:
            raise SourceError(f"{url}: cannot listen: {exc}") from None
        self.url = url
        self.geometry = (int(geometry[0]), int(geometry[1]))
        self.max_queued = 8
        self.sent_events = 0
        self.sent_batches = 0

    def clients(self) -> int:
        return int(self.writer.getClientCount())

    def packer(self):
        """What turns packets into what ``write`` takes: dv ``EventStore`` objects (dvstore.py)."""
        from .dvstore import StoreMaker

        return StoreMaker(self.geometry)

    def write(self, store, n_events: int) -> None:
        """Queue one dv ``EventStore`` of ``n_events`` events, after waiting for room in the writer's
        bounded queue (it drops packets when full)."""
        while self.writer.getQueuedPacketCount() >= self.max_queued:
            time.sleep(0.0005)
        self.writer.writeEvents(store)
        self.sent_events += n_events
        self.sent_batches += 1

    def drain(self, timeout_s: float = 10.0) -> bool:
        """Wait until the writer's queue is empty (True) or ``timeout_s`` passed (False)."""
        end = time.monotonic() + timeout_s
        while self.writer.getQueuedPacketCount() > 0:
            if time.monotonic() > end:
                return False
            time.sleep(0.005)
        return True

    def finish(self, timeout_s: float = 10.0, settle_s: float = 0.1) -> bool:
        """End the stream without destroying the writer (its destructor deadlocks, see sources/cli.py):
        wait until the writer's queue is empty and every byte on our TCP connections was acknowledged
        by its receiver (Linux ``/proc/net/tcp`` tx_queue 0), both for ``settle_s`` on end (the
        writer's I/O thread writes a packet after taking it off its queue), then shut the connections
        down for writing (a FIN after the data). Without this, ``os._exit`` right after ``drain`` cut the last packet off (measured: the
        last 1 ms packet of the uav-mode2 replay lost). True when done; False where /proc is missing
        or ``timeout_s`` passed."""
        import socket

        port = parse_dv_url(self.url)[1]
        conns = wait_acknowledged(port, timeout_s, settle_s, idle=lambda: self.writer.getQueuedPacketCount() == 0)
        if conns is None:
            return False
        inodes = set(conns)
        for fd in os.listdir("/proc/self/fd"):
            try:
                target = os.readlink(f"/proc/self/fd/{fd}")
            except OSError:
                continue
            if target.startswith("socket:[") and int(target[8:-1]) in inodes:
                try:
                    sk = socket.socket(fileno=os.dup(int(fd)))
                    sk.shutdown(socket.SHUT_WR)
                    sk.detach()
                except OSError:
                    pass
        return True

    def close(self) -> None:
        self.writer = None


def wait_acknowledged(port: int, timeout_s: float, settle_s: float, idle=lambda: True) -> dict[int, int] | None:
    """Wait until ``idle()`` holds and every byte on the established TCP connections of local
    ``port`` was acknowledged (``_tcp_conns``: tx_queue 0), both for ``settle_s`` on end; returns
    those connections ({socket inode: 0}), or None where /proc cannot be read or ``timeout_s`` passed."""
    end = time.monotonic() + timeout_s
    quiet_since = None
    while True:
        conns = _tcp_conns(port)
        if conns is None:
            return None
        now = time.monotonic()
        if idle() and all(tx == 0 for tx in conns.values()):
            quiet_since = now if quiet_since is None else quiet_since
            if now - quiet_since >= settle_s:
                return conns
        else:
            quiet_since = None
        if now > end:
            return None
        time.sleep(0.002)


def _tcp_conns(port: int) -> dict[int, int] | None:
    """{socket inode: unacknowledged bytes} of the established TCP connections on local ``port``
    (``/proc/net/tcp``, ``tcp6``); None where they cannot be read."""
    out: dict[int, int] = {}
    found = False
    for name in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            with open(name) as f:
                lines = f.read().splitlines()[1:]
        except OSError:
            continue
        found = True
        for line in lines:
            f_ = line.split()
            if len(f_) < 10 or f_[3] != "01":  # ESTABLISHED
                continue
            if int(f_[1].rsplit(":", 1)[1], 16) != port:
                continue
            out[int(f_[9])] = int(f_[4].split(":")[0], 16)
    return out if found else None


def open_server(url: str, geometry: tuple[int, int], writer: str = "npulse", compression: str = "NONE"):
    """The server of ``npulse replay``: ``npulse`` (dvnet.NetServer, uncompressed, the default) or
    ``dv-processing`` (its ``NetworkWriter``, ``compression`` NONE, LZ4, LZ4_HIGH, ZSTD, ZSTD_HIGH)."""
    if writer == "dv-processing":
        return DvServer(url, geometry, compression=compression)
    if writer != "npulse":
        raise SourceError(f"dv writer {writer!r}: expected npulse or dv-processing")
    if compression != "NONE":
        raise SourceError(f"--compression {compression}: npulse's dv writer sends uncompressed packets; "
                          "use --writer dv-processing")
    from .dvnet import NetServer

    host, port = parse_dv_url(url)
    srv = NetServer(host, port, geometry)
    srv.url = url
    return srv


def preload_stores(chunks, geometry: tuple[int, int], batch_us: int = 1000, packer=None) -> tuple[list, int]:
    """Every dv store (or framed packet, with ``packer`` = a server's ``packer()``) of ``chunks``
    built ahead (``replay --preload``): ([(t_first, t_last, n, store)], segments). About 16 bytes
    of memory per event; the paced sends then cost only the writer's."""
    from .dvstore import StoreMaker
    from .packets import packets as _packets

    maker = packer if packer is not None else StoreMaker(geometry)
    out = [(int(p["t"][0]), int(p["t"][-1]), len(p), st) for p, st in maker.stores(_packets(chunks, batch_us))]
    return out, maker.segments


def serve_events(server: DvServer, chunks, batch_us: int = 1000, realtime: bool = False,
                 clock=time.monotonic, sleep=time.sleep, prefetch: int = 256, speed: float = 1.0,
                 preloaded: tuple[list, int] | None = None) -> dict:
    """Send sorted event chunks in batches of ``batch_us`` of event time; pace at event time with
    ``realtime`` (a batch leaves when the wall clock reaches its last event's time; ``speed`` F: at
    F times the event time's pace). The dv stores
    are built ``prefetch`` packets ahead on a thread, or taken from ``preloaded`` (``preload_stores``;
    ``chunks`` is then not read). Returns counts: ``late_batches`` (sent more than
    one batch late), ``max_late_ms``, the event-time ``span_s`` and the store ``segments``."""
    from .packets import packets as _packets

    if not speed > 0:
        raise SourceError(f"--speed must be > 0, not {speed}")
    if preloaded is not None:
        maker = None
        items, stop = iter(preloaded[0]), (lambda: None)
    else:
        maker = server.packer()
        built = read_ahead(maker.stores(_packets(chunks, batch_us)), prefetch)
        stop = built.close  # ends the builder thread (joined) before the maker is closed
        items = ((int(p["t"][0]), int(p["t"][-1]), len(p), st) for p, st in built)
    wall0 = t0 = t_last = None
    behind, max_late = 0, 0.0
    try:
        for t_first, t_last, n, store in items:
            if t0 is None:
                t0 = t_first
            if realtime:
                if wall0 is None:
                    wall0 = clock()
                wait = wall0 + (t_last - t0) / 1e6 / speed - clock()
                if wait > 0:
                    sleep(wait)
                else:
                    max_late = max(max_late, -wait)
                    if wait < -batch_us / 1e6 / speed:
                        behind += 1
            server.write(store, n)
    finally:
        stop()
        if maker is not None:
            maker.close()
    return {"events": server.sent_events, "batches": server.sent_batches, "late_batches": behind,
            "max_late_ms": round(max_late * 1e3, 3), "span_s": round((t_last - t0) / 1e6, 6) if t0 is not None else 0.0,
            "segments": maker.segments if maker is not None else preloaded[1], "preloaded": preloaded is not None,
            "lost_clients": getattr(server, "lost_clients", None)}
