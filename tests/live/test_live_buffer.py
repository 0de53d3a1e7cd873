"""LiveBuffer: the drop-oldest policy with coalesced reads and conversion on the consumer's side
(host/sources/live.py), and DvSource.to_events on real dv-processing EventStores."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from npulse.host.events.dtype import EVENT_DTYPE, make_events
from npulse.host.sources.live import LiveBuffer


class RawSource:
    """A source with native chunks (tuples of lists, as a camera SDK's batches), counting the
    conversions: what LiveBuffer converts is what it hands out, never what it dropped."""

    def __init__(self):
        self.meta: dict = {}
        self.converted: list[int] = []  # first x of every chunk converted

    def next_raw(self):
        raise StopIteration  # nothing arrives by itself: the tests put() the chunks

    @staticmethod
    def raw_len(c) -> int:
        return len(c[0])

    def to_events(self, chunks):
        self.converted += [c[0][0] for c in chunks]
        return np.concatenate([make_events(*c) for c in chunks])

    def close(self):
        pass


def _chunk(i: int, n: int):
    return ([i] * n, list(range(n)), [i * 1000 + j for j in range(n)], [1] * n)


def _buffer(max_events, coalesce_events):
    src = RawSource()
    buf = LiveBuffer(src, max_events=max_events, coalesce_events=coalesce_events)
    buf.thread.join()  # the source ended at once; puts come from the test
    buf.done = False
    return src, buf


def _read(buf):
    buf.done = True  # so a read on an empty buffer ends instead of waiting
    try:
        return next(buf)
    except StopIteration:
        return None
    finally:
        buf.done = False


def test_backlog_is_one_read_in_order_and_dropped_chunks_are_never_converted():
    src, buf = _buffer(max_events=10, coalesce_events=1000)
    for i in range(5):
        buf.put(_chunk(i, 4), arrival=100.0 + i)
    ev = _read(buf)
    # 20 events into a buffer of 10: chunks 0-2 dropped oldest first, 3 and 4 handed out as one array
    assert ev.dtype == EVENT_DTYPE and ev["x"].tolist() == [3] * 4 + [4] * 4
    assert ev["t"].tolist() == [3000, 3001, 3002, 3003, 4000, 4001, 4002, 4003]
    assert src.converted == [3, 4]  # the dropped ones cost no conversion
    s = buf.stats
    assert (s["received_chunks"], s["received_events"], s["dropped_chunks"], s["dropped_events"], s["reads"]) == \
        (5, 20, 3, 12, 1)
    # latency: the chunk that brought the stream to t, not the newest of the read
    assert buf.arrival_at(3002) == 103.0 and buf.arrival_at(3003) == 103.0 and buf.arrival_at(3004) == 104.0
    assert buf.arrival_at(10**9) == 104.0 == buf.last_arrival
    assert _read(buf) is None


def test_reads_stop_at_coalesce_events_but_take_at_least_one_chunk():
    src, buf = _buffer(max_events=1000, coalesce_events=10)
    for i, n in enumerate([4, 4, 4, 30, 2]):
        buf.put(_chunk(i, n))
    sizes = []
    while (ev := _read(buf)) is not None:
        sizes.append(sorted(set(ev["x"].tolist())))
    assert sizes == [[0, 1], [2], [3], [4]]  # 4+4 (a third would pass 10), 4 (30 would), 30 alone, 2
    assert buf.buffered == 0 and buf.stats["reads"] == 4


@settings(max_examples=150, deadline=None)
@given(ops=st.lists(st.one_of(st.integers(1, 40), st.just(0)), max_size=60),
       max_events=st.integers(1, 100), coalesce=st.integers(1, 100))
def test_every_event_is_handed_out_once_in_order_or_counted_dropped(ops, max_events, coalesce):
    """Chunks put (n > 0) and reads (0) interleaved: what is read is the chunks not dropped, in order,
    each whole and once; received = read + dropped; the drops are the oldest chunks at the time."""
    src, buf = _buffer(max_events=max_events, coalesce_events=coalesce)
    sizes, got, i = {}, [], 0
    for n in ops:
        if n:
            sizes[i] = n
            buf.put(_chunk(i, n))
            i += 1
        elif (ev := _read(buf)) is not None:
            got.append(ev)
    while (ev := _read(buf)) is not None:
        got.append(ev)
    for ev in got:  # a read holds whole chunks: more than one only within coalesce_events
        ids = list(dict.fromkeys(ev["x"].tolist()))
        assert len(ids) == 1 or len(ev) <= coalesce
        assert [sizes[k] for k in ids] == [int((ev["x"] == k).sum()) for k in ids]
    out = np.concatenate(got) if got else np.zeros(0, EVENT_DTYPE)
    kept = list(dict.fromkeys(out["x"].tolist()))
    assert kept == sorted(kept)  # in order, each chunk once
    assert np.array_equal(out["t"], np.concatenate([np.asarray(_chunk(k, sizes[k])[2]) for k in kept]) if kept
                          else out["t"])
    s = buf.stats
    assert s["received_events"] == sum(sizes.values()) == len(out) + s["dropped_events"]
    assert s["received_chunks"] == len(sizes) == len(kept) + s["dropped_chunks"]
    assert src.converted == kept
    assert s["max_buffered_events"] <= max(max_events, max(sizes.values(), default=0))


def test_dv_batches_convert_to_the_event_dtype_exactly():
    pytest.importorskip("dv_processing")
    from npulse.host.sources.dv import DvSource
    from npulse.host.sources.dvstore import StoreMaker

    rng = np.random.default_rng(7)
    n = 3000
    ev = make_events(rng.integers(0, 640, n), rng.integers(0, 480, n), np.sort(rng.integers(0, 10**6, n)),
                     rng.integers(0, 2, n))
    parts = [ev[:1000], ev[1000:1001], ev[1001:]]
    stores = [s for _, s in StoreMaker((640, 480)).stores(iter(parts))]
    assert [DvSource.raw_len(s) for s in stores] == [1000, 1, 1999]
    got = DvSource.to_events(stores)
    assert got.dtype == EVENT_DTYPE and np.array_equal(got, ev)
    assert np.array_equal(DvSource.to_events(stores[1:2]), ev[1000:1001])


def test_replay_preload_sends_the_same_events(tmp_path):
    """``replay --preload`` (every packet built before ``listening on``) sends exactly the events of
    the file, in packets of --batch-us, like the streamed build; read back through the live buffer."""
    pytest.importorskip("dv_processing")
    import json
    import subprocess
    import sys

    from _livehelpers import free_tcp_port
    from npulse.host.events.open import write_events
    from npulse.host.sources import open_source

    rng = np.random.default_rng(3)
    n = 20_000
    ev = make_events(rng.integers(0, 320, n), rng.integers(0, 240, n), np.sort(rng.integers(0, 200_000, n)),
                     rng.integers(0, 2, n))
    path = tmp_path / "ev.npy"
    write_events(path, ev)
    port = free_tcp_port()
    p = subprocess.Popen([sys.executable, "-m", "npulse.host.cli", "replay", str(path), "--to",
                          f"dv://127.0.0.1:{port}", "--json", "--preload", "--realtime", "--speed", "4",
                          "--batch-us", "5000"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline().startswith("listening on dv://"), p.stderr.read()
        with open_source(f"dv://127.0.0.1:{port}", max_events=10 * n) as src:
            got = np.concatenate(list(src))
            stats = dict(src.stats)
        out, err = p.communicate(timeout=60)
    finally:
        p.kill()
    assert p.returncode == 0, err
    summary = json.loads(out.splitlines()[-1])
    assert summary["preloaded"] is True and summary["events"] == n and summary["finished"] is True
    assert stats["received_events"] == n and stats["dropped_events"] == 0
    assert stats["received_chunks"] == summary["batches"] == len(np.unique(ev["t"] // 5000))
    assert np.array_equal(got, ev)


def test_warm_up_runs_the_decoder_on_a_throwaway_receiver():
    """The live receive's warm-up reaches the decoder (messages come out of the synthetic blinkers),
    on its own receiver: a fresh one afterwards starts from nothing."""
    import argparse

    from npulse.host.cmd_decode import add_receiver_args, receiver_for
    from npulse.host.sources.warmup import blinker_events, warm_up

    ev = blinker_events()
    assert np.all(np.diff(ev["t"]) >= 0) and ev["x"].max() < 640 and ev["y"].max() < 480
    p = argparse.ArgumentParser()
    add_receiver_args(p)
    args = p.parse_args(["--codebook", "paper-90"])
    made = []

    def make(meta):
        made.append(receiver_for(args, meta))
        return made[-1]

    w = warm_up(make)
    assert w["messages"] >= 1 and len(made) == 1 and made[0].stats["events"] == len(ev)
    assert receiver_for(args, {"geometry": [640, 480]}).stats["events"] == 0
