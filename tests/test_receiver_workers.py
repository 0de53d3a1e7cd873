"""``workers``: the receiver's filter kernel over bands of the sensor's pixel rows on threads gives
exactly what one pass gives (``filters.filter_events``), and so the same messages; ``--workers`` on
the CLI. No timing here (speed: README's "Measured" table and docs/results/measured.md, ``npulse bench --workers``)."""

from __future__ import annotations

import json
import os
import sys
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from npulse.host.events.dtype import EVENT_DTYPE
from npulse.host.receiver import Receiver, ReceiverConfig
from npulse.host.receiver.filters import FilterStage, HotPixelCensus, PixelState, band_edges, filter_events
from npulse.host.receiver.receiver import ReceiverError
from npulse.protocol import messages
from npulse.protocol.generated import Paper90Codec
from npulse.protocol.timeline import build_timeline

from receiver_synth import render

CB = Paper90Codec.codebook()
POOL = ThreadPoolExecutor(4)


def _events(rng, n, w, h, span_us):
    ev = np.empty(n, dtype=EVENT_DTYPE)
    ev["x"] = rng.integers(0, w + 2, n)  # a few off the sensor (counted, never kept)
    ev["y"] = rng.integers(0, h + 2, n)
    ev["t"] = np.sort(rng.integers(0, span_us, n))
    ev["p"] = rng.integers(0, 2, n)
    return ev


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31), st.integers(2, 7), st.sampled_from([0, 150, 900]), st.integers(1, 4))
def test_bands_filter_exactly_as_one_pass(seed, bands, refractory, calls):
    """Random events on a small sensor (every band edge has neighbours firing across it), hot
    pixels masked, any refractory time, several calls carrying state: every keep mask, the
    outside count and the pixel state equal those of one pass over the whole sensor."""
    rng = np.random.default_rng(seed)
    w, h = 9, 11
    cfg = ReceiverConfig(refractory_us=refractory, highpass_us=3000, highpass_min_us=200, neighbour_us=2000)
    states = []
    for b in (1, bands):
        px = PixelState(w, h)
        hot = HotPixelCensus(px, 10**12, 20.0, 200)
        hot.mask[np.random.default_rng(seed + 1).random(w * h) < 0.1] = True
        hot.bits = np.packbits(hot.mask, bitorder="little")
        out = []
        r = np.random.default_rng(seed)
        for c in range(calls):
            ev = _events(r, 400, w, h, 20_000)
            ev["t"] += c * 20_000
            out.append(filter_events(ev, px, cfg, hot, POOL, b))
        states.append((out, px.rows.copy()))
    (one, rows1), (many, rows_b) = states
    for (r1, d1, o1), (rb, db, ob) in zip(one, many):
        assert np.array_equal(r1, rb) and np.array_equal(d1, db) and o1 == ob
    assert np.array_equal(rows1, rows_b)
    assert any(d.any() for _, d, _ in one)  # the neighbour test did keep events


def test_band_edges_balance_and_cover():
    y = np.r_[np.zeros(100, int), np.full(100, 50), np.arange(720)]
    e = band_edges(y, 720, 3)
    assert e[0] == 0 and e[-1] == 720 and all(a < b for a, b in zip(e, e[1:])) and len(e) == 4
    assert band_edges(np.zeros(5, int), 3, 8) == [0, 1, 2, 3]  # never more bands than rows


def _scene():
    trs = [messages.mode1_value(CB, "gyroscope", "x", 0.258), messages.mode3_ids(CB),
           messages.offline(CB, ["Low battery"])]
    return render(build_timeline(CB, trs).edges, [(400, 300), (480, 300), (400, 380), (470, 390)], seed=7,
                  noise_hz=200_000)


SCENE = _scene()


def _decode(workers, chunks=(50_000, 200_000)):
    rx = Receiver(CB, ReceiverConfig(), workers=workers)
    out = []
    for part in np.split(SCENE, list(chunks)):
        out += rx.feed(part)
    out += rx.flush()
    rx.close()
    return [m.to_dict() for m in out], rx.stats


def test_two_and_three_workers_give_the_messages_of_one(monkeypatch):
    """2 workers: the filter goes ahead on a thread of its own; 3: also in 2 bands. Messages and
    stats equal one worker's, fed in chunks."""
    monkeypatch.setattr(FilterStage, "BAND_MIN_EVENTS", 1)  # bands in every step of this small scene
    calls = []
    real = filter_events.__globals__["_filter_band"]

    def counted(*a):
        calls.append(a[6:8])  # y0, y1
        return real(*a)

    msgs1, stats1 = _decode(1)
    monkeypatch.setitem(filter_events.__globals__, "_filter_band", counted)
    ahead = []
    real_ahead = Receiver._filter_ahead

    def counted_ahead(self):
        real_ahead(self)
        if self._ahead:
            ahead.append(self._ahead[-1][0])

    monkeypatch.setattr(Receiver, "_filter_ahead", counted_ahead)
    msgs2, stats2 = _decode(2)
    assert len(ahead) > 100 and not {c for c in calls if c[0] > 0}, "filtered ahead, in one band"
    msgs3, stats3 = _decode(3)
    assert {c for c in calls if c[0] > 0}, "two bands were filtered"
    assert msgs2 == msgs1 and stats2 == stats1
    assert msgs3 == msgs1 and stats3 == stats1
    assert sum(m["status"] == "ok" for m in msgs1) >= 3


def test_workers_must_be_a_positive_integer():
    for bad in (0, -1, 1.5):
        with pytest.raises(ReceiverError, match="workers"):
            Receiver(CB, workers=bad)


def test_decode_cli_workers(tmp_path, capsys):
    """``npulse decode --workers 2`` prints what ``--workers 1`` prints; ``--workers 0`` is an error
    (in process: the CLI's ``main``)."""
    from npulse.host.cli import main
    from npulse.host.events.npyfmt import write_npy

    write_npy(tmp_path / "scene.npy", SCENE)
    outs = []
    for w in ("1", "2"):
        assert main(["decode", str(tmp_path / "scene.npy"), "--codebook", "paper-90", "--json", "--workers", w]) == 0
        lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
        assert lines[-1]["workers"] == int(w)
        outs.append((lines[:-1], lines[-1]["stats"]))
    assert outs[0] == outs[1] and any(m["status"] == "ok" for m in outs[0][0])
    with pytest.raises(SystemExit) as exc:
        main(["decode", str(tmp_path / "scene.npy"), "--codebook", "paper-90", "--workers", "0"])
    assert exc.value.code != 0 and "--workers must be an integer >= 1" in capsys.readouterr().err


def test_bench_workers_reports_the_one_worker_run():
    """``npulse bench --workers 2``: a one-worker run on the same file in the same run, the
    speed-up over it (a measurement: not asserted) and whether the messages are identical (they are)."""
    from test_cli import npulse

    rep = json.loads(npulse("bench", "--scenario", "indoor-dark", "--duration", "0.3", "--evt3-events", "50000",
                            "--workers", "2", "--json").stdout)
    assert rep["workers"] == 2 and rep["messages_identical_to_one_worker"] is True
    assert rep["speedup_vs_one_worker"] > 0 and rep["one_worker"]["end_to_end_mev_s"] > 0


def _with_gaps(ev, gaps):
    t = ev["t"].copy()
    for cut, gap in gaps:
        t = np.where(ev["t"] >= cut, t + gap, t)
    out = ev.copy()
    out["t"] = t
    return out


@settings(max_examples=4, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 1_500_000), st.integers(1, 3_000_000)), max_size=3),
       st.lists(st.integers(1, SCENE.size - 1), max_size=5, unique=True))
def test_filter_ahead_with_idle_jumps_and_any_chunks(gaps, cuts):
    """Silences (idle jumps, hot-pixel census periods passing) and any chunking: 2 workers give
    the messages and stats of 1."""
    ev = _with_gaps(SCENE, gaps)
    res = []
    for w in (1, 2):
        rx = Receiver(CB, ReceiverConfig(hot_pixel_period_us=300_000), workers=w)
        out = []
        for part in np.split(ev, sorted(cuts)):
            out += rx.feed(part)
        out += rx.flush()
        rx.close()
        res.append(([m.to_dict() for m in out], rx.stats))
    assert res[0] == res[1]


def _census_reference(counts, w, h, ratio, min_count):
    """The hot-pixel rule with whole-array operations (the census before its kernel)."""
    c = counts.reshape(h, w)
    pad = np.pad(c, 1)
    neigh = np.zeros_like(c)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            if dx or dy:
                neigh = np.maximum(neigh, pad[1 + dy:1 + dy + h, 1 + dx:1 + dx + w])
    return ((c >= min_count) & (c > ratio * neigh)).ravel()


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31), st.integers(1, 30), st.integers(1, 20), st.sampled_from([0.5, 1.0, 3.0, 20.0]),
       st.sampled_from([0, 1, 30, 200]))
def test_census_kernel_is_the_hot_pixel_rule(seed, w, h, ratio, min_count):
    rng = np.random.default_rng(seed)
    px = PixelState(w, h)
    counts = np.where(rng.random(w * h) < 0.5, 0, rng.integers(0, 400, w * h)).astype(np.int32)
    px.rows[:, 3] = counts
    census = HotPixelCensus(px, 10, ratio, min_count)
    before = rng.random(w * h) < 0.05
    census.mask[:] = before
    census._census()
    want = before | _census_reference(counts, w, h, ratio, min_count)
    assert np.array_equal(census.mask, want) and census.masked_total == int(want.sum())
    assert np.array_equal(census.bits, np.packbits(want, bitorder="little")) and not px.rows[:, 3].any()


def test_read_ahead_keeps_order_raises_where_the_source_failed_and_stops_early():
    import threading

    from npulse.host.events.readahead import read_ahead

    assert list(read_ahead(iter(range(50)), depth=3)) == list(range(50))

    def failing():
        yield from range(3)
        raise ValueError("bad word at byte 12")

    got = []
    with pytest.raises(ValueError, match="byte 12"):
        for x in read_ahead(failing()):
            got.append(x)
    assert got == [0, 1, 2]

    pulled = []

    def endless():
        i = 0
        while True:
            pulled.append(i)
            yield i
            i += 1

    gen = read_ahead(endless(), depth=2)
    assert next(gen) == 0
    gen.close()  # the reading thread is joined here
    n = len(pulled)
    assert not any(t.name == "npulse-read-ahead" for t in threading.enumerate())
    assert len(pulled) == n <= 5


def test_kernels_on_worker_threads_release_the_gil():
    """``--workers``: the reader, filter and pulses kernels run beside each other on threads, so
    each must drop the GIL while it runs (numba ``nogil``); pulses' kernels held it before."""
    from npulse.host.events import evt2, evt3, stream
    from npulse.host.receiver import chunktimes, detect, filters, pulses

    for k in (evt3.decode_evt3, evt2.EVT2.kernel, chunktimes._times, chunktimes._in_order, filters._take_rows,
              stream._outside, filters._filter_band, filters._filter_whole, filters._census_kernel, pulses._extract,
              pulses._paint_discs,
              pulses._disc_radii, detect._grid_moments):
        assert k.targetoptions.get("nogil") is True, k.py_func.__name__


def test_bench_warm_up_runs_every_stage(tmp_path, monkeypatch):
    """``npulse bench`` warms up on the file's first 0.3 s, fed and flushed, so that the kernels
    are compiled before the timed runs: the pulses stage extracts edges in it (the old warm-up fed
    50,000 events, less than one step: no step ran, pulses' kernels compiled inside the timed run)."""
    from npulse.host import cmd_bench
    from npulse.host.events.open import write_events
    from npulse.host.receiver.pulses import PulseStage

    path = tmp_path / "scene.raw"
    write_events(path, SCENE, fmt="evt3", geometry=(1280, 720))
    calls = []
    real = PulseStage._edges
    monkeypatch.setattr(PulseStage, "_edges", lambda self, ev, keep: calls.append(ev.size) or real(self, ev, keep))
    rep = cmd_bench._warm_up(path, CB, ReceiverConfig(), 2)
    assert calls and sum(calls) > 0
    assert rep["events"] > 0 and rep["stream_us"] == cmd_bench.WARM_US >= 300_000


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2**31), st.integers(1, 4))
def test_detection_events_as_indices_are_the_mask_in_stream_order(seed, bands):
    """The kernel writes the indices of the events kept for detection (``filters.filter_step``);
    in one band or several they are increasing and pick exactly the mask's events, and
    ``FilterStage`` hands detection those events in stream order."""
    from npulse.host.receiver.filters import filter_step

    rng = np.random.default_rng(seed)
    w, h = 9, 11
    cfg = ReceiverConfig(highpass_us=3000, highpass_min_us=200, neighbour_us=2000)
    fcfg = Receiver(CB, cfg).filter.cfg
    px, ref_px = PixelState(w, h), PixelState(w, h)
    hot, ref_hot = HotPixelCensus(px, 10**12, 20.0, 200), HotPixelCensus(ref_px, 10**12, 20.0, 200)
    stage = FilterStage(fcfg, w, h, bands, POOL)
    for c in range(3):
        ev = _events(rng, 400, w, h, 20_000)
        ev["t"] += c * 20_000
        _, keep_det, _ = filter_events(ev, ref_px, fcfg, ref_hot)
        _, idx, _, _ = filter_step(ev, px, fcfg, hot, POOL, bands)
        assert np.array_equal(idx, np.flatnonzero(keep_det)) and np.all(np.diff(idx) > 0)
        stage.BAND_MIN_EVENTS = 1
        _, det, _, _ = stage.run(ev, c, c * 20_000)
        assert det.tobytes() == ev[keep_det].tobytes()


def _odd_chunks(parts: list[np.ndarray], odd: list[tuple[str, int]]) -> list[np.ndarray]:
    """The chunks with some made odd, each at chunk index ``i`` (mod the count): ``unsorted`` (two
    events swapped), ``overlap`` (ten events of the chunk before moved into it: it starts before the
    last buffered event), ``late`` (an event long before it), ``metavision`` (another field order:
    converted), ``empty`` (an empty chunk put before it)."""
    parts = [p.copy() for p in parts]
    # another field order last: the moves between chunks concatenate records of one dtype
    for kind, i in sorted(odd, key=lambda k: k[0] == "metavision"):
        i %= len(parts)
        p = parts[i]
        if kind == "unsorted" and p.size > 3:
            p[[1, p.size - 2]] = p[[p.size - 2, 1]]
        elif kind == "overlap" and i > 0 and parts[i - 1].size > 20:
            moved = parts[i - 1][-11:-1]
            parts[i - 1] = np.concatenate([parts[i - 1][:-11], parts[i - 1][-1:]])
            parts[i] = np.concatenate([moved, p])
        elif kind == "late" and i > 0:
            early = p[:1].copy()
            early["t"] -= 60_000
            parts[i] = np.concatenate([early, p])
        elif kind == "metavision":
            mv = np.empty(p.size, dtype=[("x", "<u2"), ("y", "<u2"), ("p", "<i2"), ("t", "<i8")])
            for f in ("x", "y", "p", "t"):
                mv[f] = p[f]
            parts[i] = mv
        elif kind == "empty":
            parts.insert(i, SCENE[:0])
    return parts


@settings(max_examples=6, deadline=None)
@given(st.lists(st.integers(1, SCENE.size - 1), min_size=1, max_size=8, unique=True),
       st.lists(st.tuples(st.sampled_from(["unsorted", "overlap", "late", "metavision", "empty"]),
                          st.integers(0, 8)), max_size=3))
def test_decode_chunks_on_two_workers_gives_what_feed_gives_on_one(cuts, odd):
    """``decode_chunks`` with 2 workers (the chunks read on a thread, taken in while the steps
    before them run, the filter going on into their steps) gives the messages, stats and warnings
    (in order) of ``feed`` of each chunk and ``flush`` on one worker, also with chunks out of order,
    overlapping, with late events, in another dtype, empty."""
    parts = _odd_chunks(np.split(SCENE, sorted(cuts)), odd)
    rx1 = Receiver(CB, ReceiverConfig(), workers=1)
    out1 = [m for p in parts for m in rx1.feed(p)] + rx1.flush()
    rx2 = Receiver(CB, ReceiverConfig(), workers=2)
    out2 = list(rx2.decode_chunks(iter(parts)))
    rx2.close()
    assert [m.to_dict() for m in out2] == [m.to_dict() for m in out1]
    assert rx2.stats == rx1.stats and rx2.warnings == rx1.warnings
    assert sum(m.status == "ok" for m in out1) >= 3


def test_decode_chunks_filters_ahead_across_chunks(monkeypatch):
    """With 2 workers, ``decode_chunks`` takes a chunk in while the steps of the one before still
    run, and the filter thread is then ahead by several steps, into the later chunk (with ``feed``
    alone it stops at the end of each call's chunk); one worker's messages."""
    seen = {"early": 0, "depth": 0, "crossed": 0}
    real_early, real_ahead = Receiver._append_early, Receiver._filter_ahead

    def early(self, events):
        ok = real_early(self, events)
        seen["early"] += ok
        return ok

    def ahead(self):
        real_ahead(self)
        seen["depth"] = max(seen["depth"], len(self._ahead))
        if self._ahead and len(self.chunks) > 1:
            seen["crossed"] += self._ahead[-1][0] > int(self.chunks[0][1][-1]) // self.cfg.step_us

    monkeypatch.setattr(Receiver, "_append_early", early)
    monkeypatch.setattr(Receiver, "_filter_ahead", ahead)
    parts = np.array_split(SCENE, 12)
    rx = Receiver(CB, ReceiverConfig(), workers=2)
    out = list(rx.decode_chunks(parts))
    rx.close()
    msgs1, stats1 = _decode(1, [p.size for p in parts[:1]])
    assert [m.to_dict() for m in out] == msgs1 and rx.stats == stats1
    assert seen["early"] >= 1 and seen["depth"] > 1 and seen["crossed"] >= 1, seen
    rx3 = Receiver(CB, ReceiverConfig(), workers=3)  # and with the filter in bands as well
    assert [m.to_dict() for m in rx3.decode_chunks(parts)] == msgs1 and rx3.stats == stats1
    rx3.close()


def test_decode_chunks_gives_the_messages_before_a_read_error():
    """A source that fails after some chunks: ``decode_chunks`` on 2 workers gives the messages
    that ``feed`` of the chunks before the error gives on one, then raises the error."""
    parts = np.array_split(SCENE, 40)  # ~5 steps each: the steps of several are still to run at the error
    rx1 = Receiver(CB, ReceiverConfig(), workers=1)
    per_call = [[m.to_dict() for m in rx1.feed(p)] for p in parts]
    k = max(i + 1 for i in range(len(parts) - 1) if per_call[i])  # the last call's chunk gave messages
    want = [m for out in per_call[:k] for m in out]

    def failing():
        yield from parts[:k]
        raise ValueError("bad word at byte 99")

    rx2 = Receiver(CB, ReceiverConfig(), workers=2)
    got = []
    with pytest.raises(ValueError, match="byte 99"):
        for m in rx2.decode_chunks(failing()):
            got.append(m.to_dict())
    rx2.close()
    assert got == want and want


def test_decode_chunks_on_one_worker_is_feed_and_flush():
    parts = np.array_split(SCENE, 5)
    rx = Receiver(CB, ReceiverConfig(), workers=1)
    out = [m.to_dict() for m in rx.decode_chunks(parts)]
    ref = Receiver(CB, ReceiverConfig(), workers=1)
    assert out == [m.to_dict() for m in [m for p in parts for m in ref.feed(p)] + ref.flush()]


def test_read_ahead_reads_at_most_ahead_items_not_yet_taken():
    """``ReadAhead(chunks, ahead)``: when the thread starts reading item i, at least i - ahead + 1
    items were asked for (so with ahead=1 a chunk is read only once the one before was taken);
    ``get(block=False)`` says EMPTY rather than waiting; an error is raised at its place."""
    from npulse.host.events.readahead import EMPTY, ReadAhead

    for ahead in (1, 3):
        asked = [0]
        late = []

        def source():
            for i in range(40):
                if i > asked[0] + ahead - 1:
                    late.append(i)
                yield i

        ra = ReadAhead(source(), ahead)
        got = []
        while True:
            asked[0] += 1
            x = ra.get()
            if x is ReadAhead.END:
                break
            got.append(x)
        ra.close()
        assert got == list(range(40)) and not late

    gate = threading.Event()

    def slow():
        gate.wait()
        yield 1
        raise ValueError("bad word at byte 7")

    if sys.platform.startswith("linux"):  # the reading thread runs nicer than the one that made it
        mine = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())
        seen = []

        def niced():
            seen.append(os.getpriority(os.PRIO_PROCESS, threading.get_native_id()))
            yield 0

        ra = ReadAhead(niced(), 1, nice=3)
        assert ra.get() == 0 and ra.get() is ReadAhead.END
        ra.close()
        assert seen == [min(19, mine + 3)]

    ra = ReadAhead(slow(), 1)
    assert ra.get(block=False) is EMPTY  # the thread waits at the gate: nothing read yet
    gate.set()
    assert ra.get() == 1
    with pytest.raises(ValueError, match="byte 7"):
        ra.get()
    ra.close()


def test_feed_leaves_no_view_of_the_chunk_buffered():
    """After a feed call the events of the step not yet complete are an array of their own when
    they are a small part of the chunk (a reader's chunk buffer can be reused), same events."""
    part = SCENE[:200_000]
    rx = Receiver(CB, ReceiverConfig())
    rx.feed(part)
    tail = rx.chunks[0][0]
    assert not np.shares_memory(tail, part)
    assert tail.tobytes() == part[part.size - tail.size:].tobytes()
