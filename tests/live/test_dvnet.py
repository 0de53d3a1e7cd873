"""npulse's dv network stream (host/sources/dvnet.py) against the real dv-processing on loopback:
its server is read by dv-processing's ``NetworkReader``, its reader reads what dv-processing's
``NetworkWriter`` sends (uncompressed), compressed streams go to dv-processing's reader; the
reader loses nothing at the end of a stream; bad bytes are errors naming the offset."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import threading

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from _livehelpers import free_tcp_port
from npulse.host.events.dtype import make_events
from npulse.host.events.open import write_events
from npulse.host.sources import SourceError, open_source
from npulse.host.sources.dv import DvSource
from npulse.host.sources.dvnet import (NetReader, framed_packet, packet_events, parse_header, stream_header,
                                       to_events)
from npulse.host.sources.dvstore import dv_events, packet_bytes
from npulse.host.sources.live import LiveBuffer

N = 20_000


@pytest.fixture(scope="module")
def rec(tmp_path_factory):
    rng = np.random.default_rng(11)
    ev = make_events(rng.integers(0, 320, N), rng.integers(0, 240, N), np.sort(rng.integers(0, 200_000, N)),
                     rng.integers(0, 2, N))
    path = tmp_path_factory.mktemp("dvnet") / "ev.npy"
    write_events(path, ev)
    return ev, path


def _replay(path, port, *extra):
    p = subprocess.Popen([sys.executable, "-m", "npulse.host.cli", "replay", str(path), "--to",
                          f"dv://127.0.0.1:{port}", "--json", "--realtime", "--speed", "4", "--batch-us", "5000",
                          *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = p.stdout.readline()  # readiness line
    assert line.startswith("listening on dv://"), p.stderr.read()
    return p


def _receive(path, readers, *extra):
    """Replay ``path`` to one DvSource per reader in ``readers`` (connected in that order, all
    before it sends: ``--clients``), read each through a LiveBuffer: [(events, meta, stats)], summary."""
    port = free_tcp_port()
    p = _replay(path, port, "--clients", str(len(readers)), *extra)
    try:
        bufs = [LiveBuffer(DvSource(f"dv://127.0.0.1:{port}", reader=r), max_events=10 * N) for r in readers]
        got = []
        for b in bufs:
            with b:
                parts = list(b)
                got.append((np.concatenate(parts) if parts else make_events([], [], [], []), dict(b.meta),
                            dict(b.stats)))
        out, err = p.communicate(timeout=60)
    finally:
        p.kill()
    assert p.returncode == 0, err
    return got, json.loads(out.splitlines()[-1])


def test_npulse_server_is_read_bit_identical_by_both_readers(rec):
    """npulse's server (replay's default) to npulse's reader and dv-processing's, at once."""
    pytest.importorskip("dv_processing")
    ev, path = rec
    got, sent = _receive(path, ["npulse", "dv-processing"])
    assert sent["writer"] == "npulse" and sent["events"] == N and sent["finished"]
    for reader, (evs, meta, stats) in zip(["npulse", "dv-processing"], got):
        assert meta["dv_reader"] == reader and meta["geometry"] == [320, 240]
        assert np.array_equal(evs, ev)
        assert stats["received_chunks"] == sent["batches"] == len(np.unique(ev["t"] // 5000))
        assert stats["stream_cpu_s"] is not None and stats["stream_cpu_s"] >= 0


def test_npulse_reader_reads_the_networkwriter_bit_identical(rec):
    """dv-processing's NetworkWriter (uncompressed) to npulse's reader, chosen by open_source."""
    pytest.importorskip("dv_processing")
    ev, path = rec
    port = free_tcp_port()
    p = _replay(path, port, "--writer", "dv-processing")
    try:
        with open_source(f"dv://127.0.0.1:{port}", max_events=10 * N, dv_reader="auto") as src:
            evs = np.concatenate(list(src))
            meta, stats = dict(src.meta), dict(src.stats)
        out, err = p.communicate(timeout=60)
    finally:
        p.kill()
    assert p.returncode == 0, err
    sent = json.loads(out.splitlines()[-1])
    assert sent["writer"] == "dv-processing" and sent["finished"]
    assert meta["dv_reader"] == "npulse" and meta["dv_compression"] == "NONE"
    assert np.array_equal(evs, ev) and stats["dropped_events"] == 0


def test_compressed_stream_goes_to_dv_processing(rec):
    """An LZ4 stream (as a DV server may send): dv-processing's reader reads it bit-identical;
    ``auto`` sees LZ4 in the header and hands it to dv-processing (a second connection: what was
    sent before it connected is not there, what comes is the stream's end, in order); ``npulse``
    refuses it with the reason."""
    pytest.importorskip("dv_processing")
    ev, path = rec
    port = free_tcp_port()
    p = _replay(path, port, "--writer", "dv-processing", "--compression", "LZ4", "--clients", "2")
    try:
        with pytest.raises(SourceError, match="LZ4-compressed.*uncompressed streams only"):
            DvSource(f"dv://127.0.0.1:{port}", reader="npulse")  # connects and leaves: not counted
        first = LiveBuffer(DvSource(f"dv://127.0.0.1:{port}", reader="dv-processing"), max_events=10 * N)
        auto = LiveBuffer(DvSource(f"dv://127.0.0.1:{port}", reader="auto"), max_events=10 * N)
        a, b = np.concatenate(list(first)), list(auto)
        out, err = p.communicate(timeout=60)
        first.close()
        auto.close()
    finally:
        p.kill()
    assert p.returncode == 0, err
    assert json.loads(out.splitlines()[-1])["compression"] == "LZ4"
    assert first.meta["dv_reader"] == "dv-processing" and np.array_equal(a, ev)
    assert auto.meta["dv_reader"] == "dv-processing" and auto.meta["dv_compression"] == "LZ4"
    b = np.concatenate(b) if b else ev[:0]
    assert np.array_equal(b, ev[len(ev) - len(b):])


def test_npulse_compression_needs_the_dv_writer(rec):
    from _livehelpers import npulse

    rc, _, err = npulse(["replay", rec[1], "--to", f"dv://127.0.0.1:{free_tcp_port()}", "--compression", "LZ4"])
    assert rc != 0 and "--writer dv-processing" in err


def _serve_bytes(chunks: list[bytes]) -> int:
    """A one-shot TCP server (thread) sending ``chunks`` then closing at once; returns its port."""
    ls = socket.socket()
    ls.bind(("127.0.0.1", 0))
    ls.listen(1)

    def run():
        c, _ = ls.accept()
        for b in chunks:
            c.sendall(b)
        c.close()
        ls.close()

    threading.Thread(target=run, daemon=True).start()
    return ls.getsockname()[1]


def _packets(k: int, n: int = 50):
    return [make_events(np.arange(n) % 320, np.full(n, 7), np.arange(n) + 1000 * i, np.arange(n) % 2)
            for i in range(k)]


def test_reader_keeps_every_packet_when_the_stream_ends_right_after_them():
    """dv-processing's NetworkReader lost 11-57 of 300 packets sent just before the server closed
    (measured: docs/results/live.md, "npulse's own dv stream (session 9)", 243 and 289 of 300 arrived);
    npulse's reader hands out all of them, then ends."""
    pk = _packets(300)
    port = _serve_bytes([stream_header((320, 240))] + [bytes(framed_packet(p)) for p in pk])
    with DvSource(f"dv://127.0.0.1:{port}") as src:
        got = []
        while True:
            try:
                got.append(src.next_raw())
            except StopIteration:
                break
        assert src.meta["complete"] and not any(src.meta["anomalies"].values())
    assert len(got) == 300 and np.array_equal(DvSource.to_events(got), np.concatenate(pk))


def test_other_streams_are_skipped_and_a_cut_packet_is_noted():
    """A header naming the event stream as id 3: packets of stream 0 are counted and skipped; a
    packet cut by the end of the stream is noted (truncated_tail_bytes at its offset), not a crash."""
    head = stream_header((320, 240)).replace(b'name="0" path="/outInfo/0/"', b'name="3" path="/outInfo/3/"')
    a, b, c = _packets(3)
    cut = packet_bytes(c, 3)[:-5]
    chunks = [head, packet_bytes(a, 3), packet_bytes(b, 0), cut]
    port = _serve_bytes(chunks)
    with DvSource(f"dv://127.0.0.1:{port}") as src:
        got = [src.next_raw()]
        with pytest.raises(StopIteration):
            src.next_raw()
        meta = src.meta
    assert np.array_equal(to_events(got), a)
    assert meta["dv_other_packets"] == 1
    assert meta["anomalies"]["truncated_tail_bytes"] == len(cut) - 8  # its body, after the 8-byte framing
    assert meta["first_anomaly_offset"] == sum(len(x) for x in chunks[:3]) + 8


def test_framed_packet_is_the_file_layout_and_parses_back():
    ev = _packets(1, 77)[0]
    fb = framed_packet(ev)
    ref = packet_bytes(ev)  # the file's packet (dvstore.py; its 3 pad bytes per event are left unset)
    assert len(fb) == len(ref) and bytes(fb[:len(ref) - 16 * 77]) == ref[:len(ref) - 16 * 77]
    got, want = packet_events(bytes(fb[8:]), 8), dv_events(ev)
    assert all(np.array_equal(got[k], want[k]) for k in ("timestamp", "x", "y", "polarity"))
    assert np.array_equal(to_events([got]), ev)
    h = parse_header(stream_header((640, 480), "cam"))
    assert h == {"compression": "NONE", "stream_id": 0, "geometry": [640, 480], "camera": "cam"}


@settings(max_examples=150, deadline=None)
@given(data=st.binary(max_size=300), cut=st.integers(0, 200))
def test_header_and_packet_parsers_never_crash(data, cut):
    """Random bytes, and real ones cut or spliced anywhere: a parse or a SourceError, nothing else."""
    real = stream_header((64, 48))
    for fb in (data, real[:cut] + data, real[:cut]):
        try:
            parse_header(fb, 0)
        except SourceError as exc:
            assert "byte 0" in str(exc)
    pk = packet_bytes(_packets(1, 5)[0])[8:]
    for fb in (data, pk[:cut] + data, pk[:cut]):
        try:
            packet_events(fb, 8)
        except SourceError as exc:
            assert "byte 8" in str(exc)


def test_a_stalled_receiver_is_dropped_not_waited_for_forever():
    """A receiver that connects and never reads: once the socket buffers are full, the server gives
    it up after send_timeout_s (counted in lost_clients) instead of hanging the replay."""
    from npulse.host.sources.dvnet import NetServer

    port = free_tcp_port()
    srv = NetServer("127.0.0.1", port, (320, 240), send_timeout_s=0.2)
    c = socket.socket()
    c.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    c.connect(("127.0.0.1", port))
    try:
        while srv.clients() < 1 and srv.thread.is_alive():  # readiness: the server accepted it
            srv.thread.join(0.01)
        pk = framed_packet(_packets(1, 16_384)[0])  # 256 KiB
        for _ in range(400):  # at most ~100 MiB: far beyond what the kernel buffers hold
            srv.write(pk, 16_384)
            if srv.lost_clients:
                break
        assert srv.lost_clients == 1 and srv.clients() == 0
    finally:
        c.close()
        srv.close()
