"""``npulse bench``: receiver throughput and latency, measured (never asserted in tests).

1. EVT 3.0 decoding alone (synthetic events, ``npulse.host.events.bench``).
2. End to end: a simulated scenario (default ``bench-dense``, >= 10 million events/s) is written
   to an EVT 3.0 file (not timed), then read in chunks and decoded by the receiver on one core:
   million events per second of wall time. Compile time is not measured: before the timed runs the
   first 0.3 s of the file is decoded (fed and flushed, every stage runs) by each receiver the
   runs use (``warm_up`` in the report), so numba's kernels are compiled or loaded from their cache.
3. Latency: for every ok message, stream time of its emission minus the end of its last pulse
   period (the bound is G + t_p); plus the wall time of the receiver's steps (p50, p99, max), which
   adds to it when running live; peak RSS of the process that reads and decodes (the EVT 3.0
   bench and the simulation run in a child process).
4. ``--stages``: each stage's share of the end-to-end wall time (filter, detect, track, pulses,
   decode, vote, reading the file, the rest).
5. ``--workers N`` (N > 1): the receiver on N threads (``Receiver(workers=N)``, the file read ahead
   on a thread: ``Receiver.decode_chunks``), after a one-worker run on the same file in the same
   process: the speed-up over one worker, and whether the messages are identical.
6. ``--codebook FILE|NAME`` (and ``--sensor-preset NAME``): the simulated LEDs send that codebook's
   link and the receiver decodes it (its times follow the link), e.g. the fast codebooks'
   ``--codebook paper-90-tp100us --scenario uav-mode2 --sensor-preset fast``: the event rates of
   short pulses.
"""

from __future__ import annotations

import os
import resource
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from npulse.host.events.open import iter_events
from npulse.protocol.errors import NpulseError
from npulse.protocol.generated import Paper90Codec

from .output import emit_json
from .receiver import Receiver, ReceiverConfig


def register(sub) -> None:
    p = sub.add_parser("bench", help="measure receiver throughput (Mev/s) and latency")
    p.add_argument("--scenario", default="bench-dense")
    p.add_argument("--duration", type=float, default=2.0, help="simulated seconds (default 2)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--detector", choices=("grid", "dbscan", "pointnet"), default="grid")
    p.add_argument("--keep", metavar="FILE.raw", help="keep the simulated EVT 3.0 file here")
    p.add_argument("--evt3-events", type=int, default=5_000_000, help="events for the EVT 3.0 decode bench")
    p.add_argument("--stages", action="store_true", help="also time each stage of the receiver and print its "
                   "share of the receiver's time (adds a little timing overhead)")
    p.add_argument("--workers", type=_workers, default=1, metavar="N",
                   help="threads for the receiver (N > 1: also a one-worker run for the speed-up)")
    p.add_argument("--codebook", metavar="FILE|NAME", help="codebook the simulated LEDs send and the receiver "
                   "decodes (default: paper-90), e.g. codebooks/fast/paper-90-tp100us.yaml")
    p.add_argument("--sensor-preset", metavar="NAME", help="simulator sensor bias preset (npulse simulate --help)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=run)


class _TimedReceiver(Receiver):
    """The receiver, with the wall time of each step recorded."""

    def _run_step(self, final=False):
        a = time.perf_counter()
        out = super()._run_step(final)
        self.step_times.append(time.perf_counter() - a)
        return out


def _workers(text: str) -> int:
    from .cmd_decode import _workers as parse

    return parse(text)


def _decode(path, cb, cfg, workers: int, stages: bool):
    """(messages, wall s, events, s spent waiting for the reader, receiver): ``path`` decoded in
    chunks, the reading timed apart (with ``workers`` > 1 it runs ahead on a thread: the wait)."""
    rx = _TimedReceiver(cb, cfg, workers=workers)
    rx.step_times = []
    if stages:
        rx.profile()
    msgs = []
    t0 = time.perf_counter()
    n = 0
    read_s = 0.0
    with iter_events(path) as st:
        if workers > 1:  # the chunks read on a thread, taken in while the steps before them run
            msgs = list(rx.decode_chunks(st))
            n, read_s = rx.stats["events"], rx.read_wait_s
        else:
            it = iter(st)
            while True:
                a = time.perf_counter()
                chunk = next(it, None)
                read_s += time.perf_counter() - a
                if chunk is None:
                    break
                n += chunk.size
                msgs += rx.feed(chunk)
                chunk = None  # not held while the next is read: the reader can reuse its buffer
            msgs += rx.flush()
    wall = time.perf_counter() - t0
    rx.close()
    return msgs, wall, n, read_s, rx


WARM_US = 300_000  # stream time decoded before the timed runs (at least this, the first chunks up to it)


def _warm_up(path, cb, cfg, workers: int) -> dict:
    """Decode the first ``WARM_US`` of ``path`` (fed chunk by chunk, then flushed: every stage's steps
    run, numba's kernels are compiled or loaded from their cache; bench-dense's first track discs
    are painted after ~0.1 s) with each receiver the timed runs use, so that no compile time is
    measured. Returns what it decoded (events, wall s)."""
    t0 = time.perf_counter()
    n = 0
    for w in sorted({1, workers}):
        rx = Receiver(cb, cfg, workers=w)
        n = 0
        with iter_events(path, chunk_events=65_536) as st:
            first = None
            for c in st:
                first = int(c["t"][0]) if first is None else first
                rx.feed(c)
                n += c.size
                if int(c["t"][-1]) - first >= WARM_US:
                    break
        rx.flush()
        rx.hot._census()  # the hot-pixel census kernel (it runs once a period: 1 s into the timed run)
        rx.close()
    del rx
    _give_back_freed_memory()
    return {"events": n, "stream_us": WARM_US, "wall_s": time.perf_counter() - t0}


def _give_back_freed_memory() -> None:
    """Hand the memory the warm-up freed back to the system (glibc ``malloc_trim``; elsewhere
    nothing), so that the peak RSS reported is the timed run's, not the warm-up's left in the heap."""
    import ctypes
    import ctypes.util
    import gc

    gc.collect()
    name = ctypes.util.find_library("c")
    try:
        trim = ctypes.CDLL(name).malloc_trim if name else None
    except (OSError, AttributeError):
        trim = None
    if trim is not None:
        trim(0)


def _prepare(evt3_events: int, scenario: str, seed: int, duration: float, path: str, codebook: str | None = None,
             sensor_preset: str | None = None):
    """(EVT 3.0 decode kernel speed, the simulation's truth), the simulation written to ``path``
    (``codebook``: a YAML path, None: paper-90)."""
    from npulse.host.events.bench import bench_evt3
    from npulse.host.sim import write_simulation
    from npulse.protocol.codebook import load_codebook

    evt3 = bench_evt3(n_events=evt3_events, repeat=3)
    cb = load_codebook(codebook) if codebook else None
    return evt3, write_simulation(scenario, seed, duration, Path(path), codebook=cb, sensor_preset=sensor_preset)


def run(args) -> int:
    cb_path = None
    cb = Paper90Codec.codebook()
    if args.codebook:  # before the simulation: a bad file fails at once (file:line)
        from npulse.data import resolve
        from npulse.protocol.codebook import load_codebook

        cb_path = str(resolve("codebook", args.codebook))
        cb = load_codebook(cb_path)
    if args.sensor_preset:
        from .sim.presets import preset_overrides

        preset_overrides(args.sensor_preset)
    tmpdir = None
    if args.keep:
        path = Path(args.keep)
    else:
        tmpdir = tempfile.TemporaryDirectory()
        path = Path(tmpdir.name) / "bench.raw"
    # the EVT 3.0 kernel bench and the simulation run in a child process, so that this process's
    # peak RSS is the receiver's (with the reader), not the simulator's
    with ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn")) as pool:
        evt3, truth = pool.submit(_prepare, args.evt3_events, args.scenario, args.seed, args.duration,
                                  str(path), cb_path, args.sensor_preset).result()
    n_file = int(truth["events_file"]["count"])
    size = os.path.getsize(path)
    cfg = ReceiverConfig(detector=args.detector, scheme=truth["scheme"])
    warm = _warm_up(path, cb, cfg, args.workers)
    one = None
    if args.workers > 1:  # the one-worker reference, same file, same process
        msgs1, wall1 = _decode(path, cb, cfg, 1, False)[:2]  # (its receiver not kept alive beside the next run's)
        one = {"end_to_end_mev_s": n_file / wall1 / 1e6, "wall_s": wall1}
        _give_back_freed_memory()  # as after the warm-up: the peak RSS is the larger run's, not the two's heaps added
    msgs, wall, n, read_s, rx = _decode(path, cb, cfg, args.workers, args.stages)
    ok = [m for m in msgs if m.status == "ok" and m.kind == "led"]
    lat = np.array([m.t_us - m.end_us for m in ok], dtype=float)
    steps = np.array(rx.step_times) * 1e6
    report = {
        "scenario": args.scenario, "seed": args.seed, "duration_s": args.duration, "detector": args.detector,
        "codebook": cb.name, "t_p_us": cb.link.t_p, "sensor_preset": args.sensor_preset,
        "events": n, "event_rate_mev_s": n / args.duration / 1e6, "file_bytes": size,
        "evt3_decode_mev_s": evt3,
        "end_to_end_mev_s": n / wall / 1e6, "wall_s": wall, "realtime_factor": args.duration / wall,
        "messages_ok": len(ok), "messages": len(msgs),
        "latency_stream_us": {"max": float(lat.max()) if lat.size else None,
                              "median": float(np.median(lat)) if lat.size else None},
        "latency_bound_us": cb.link.G + cb.link.t_p,
        "step_wall_us": {"p50": float(np.percentile(steps, 50)), "p99": float(np.percentile(steps, 99)),
                         "max": float(steps.max())},
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,  # this process: reader + receiver
        "steps": rx.stats["steps"], "steps_run": rx.stats["steps_run"],
        "read_s": read_s, "ratio_end_to_end_vs_evt3_kernel": n / wall / 1e6 / evt3["kernel_mev_s"],
        "workers": args.workers, "warm_up": warm,
    }
    if one is not None:
        report["one_worker"] = one
        report["speedup_vs_one_worker"] = one["wall_s"] / wall
        report["messages_identical_to_one_worker"] = ([m.to_dict() for m in msgs] == [m.to_dict() for m in msgs1])
    if args.stages:
        rx_s = sum(rx.stage_s.values())
        report["stages_s"] = dict(rx.stage_s)
        report["stages_share"] = {k: v / wall for k, v in rx.stage_s.items()}
        report["stages_share"]["read"] = read_s / wall
        report["stages_share"]["other"] = max(0.0, 1.0 - (rx_s + read_s) / wall)
    if tmpdir is not None:
        tmpdir.cleanup()
    if n != n_file:
        raise NpulseError(f"read {n} events back from {path}, wrote {n_file}")
    if args.json:
        emit_json(report)
        return 0
    print(f"scenario {args.scenario} (seed {args.seed}), {args.duration:g} s: {n:,} events "
          f"({report['event_rate_mev_s']:.1f} Mev/s of stream), detector {args.detector}, codebook {cb.name} "
          f"(t_p {cb.link.t_p} us){', sensor preset ' + args.sensor_preset if args.sensor_preset else ''}")
    print(f"EVT 3.0 decode alone ({args.evt3_events:,} synthetic events): kernel {evt3['kernel_mev_s']:.0f} Mev/s, "
          f"read_evt3 {evt3['read_mev_s']:.0f} Mev/s")
    who = "one core" if args.workers == 1 else f"{args.workers} workers"
    print(f"end to end, EVT 3.0 file -> messages, {who}: {report['end_to_end_mev_s']:.1f} Mev/s "
          f"({report['realtime_factor']:.2f}x real time)")
    if one is not None:
        print(f"one worker, same file, same run: {one['end_to_end_mev_s']:.1f} Mev/s: {args.workers} workers "
              f"{report['speedup_vs_one_worker']:.2f}x that; messages "
              f"{'identical' if report['messages_identical_to_one_worker'] else 'DIFFERENT'}")
    l = report["latency_stream_us"]
    if lat.size:
        print(f"latency (end of last pulse -> emission, stream time): median {l['median'] / 1000:.1f} ms, "
              f"max {l['max'] / 1000:.1f} ms (bound G + t_p = {report['latency_bound_us'] / 1000:g} ms); "
              f"{len(ok)} ok messages")
    s = report["step_wall_us"]
    print(f"receiver step ({rx.cfg.step_us / 1000:g} ms of stream) wall time: p50 {s['p50'] / 1000:.2f} ms, "
          f"p99 {s['p99'] / 1000:.2f} ms, max {s['max'] / 1000:.2f} ms; peak RSS {report['peak_rss_mb']:.0f} MB")
    print(f"end to end / EVT 3.0 decode kernel, same run: {report['ratio_end_to_end_vs_evt3_kernel']:.3f}x")
    if args.stages:
        print("share of the end-to-end wall time per stage:")
        for k, v in sorted(report["stages_share"].items(), key=lambda kv: -kv[1]):
            extra = f" ({report['stages_s'][k]:.2f} s)" if k in report["stages_s"] else ""
            print(f"  {k:<8} {100 * v:5.1f} %{extra}")
    return 0
