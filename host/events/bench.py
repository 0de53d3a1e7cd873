"""Throughput benchmark of the EVT 3.0 decoder (one core).

``bench_evt3()`` encodes a synthetic recording with our writer (a mix of lone events and
vectorised runs, as a busy IMX636 produces), then times the decoder kernel on the words in memory
and ``read_evt3`` on the file (page cache), and returns million events per second for both.
Run: ``python -m npulse.host.events.bench``.
"""

from __future__ import annotations

import os
import tempfile
import time

import numpy as np

from .dtype import EVENT_DTYPE
from .evt3 import EVT3, decode_evt3, read_evt3
from .evt3write import write_evt3
from .rawwords import geometry_record


def synthetic_events(n: int, seed: int = 0, run_fraction: float = 0.5) -> np.ndarray:
    """``n`` events sorted by t: bursts of runs along a row (vectorisable) and lone events."""
    rng = np.random.default_rng(seed)
    ev = np.empty(n, dtype=EVENT_DTYPE)
    lens = np.where(rng.random(n) < run_fraction, rng.integers(2, 24, n), 1)
    ends = np.cumsum(lens)
    k = min(int(np.searchsorted(ends, n)) + 1, n)
    lens, ends = lens[:k], ends[:k]
    starts = ends - lens
    gid = np.repeat(np.arange(k), lens)[:n]
    within = np.arange(n) - starts[gid]
    x0 = rng.integers(0, 1280 - 24, k)
    ev["x"] = x0[gid] + within
    ev["y"] = rng.integers(0, 720, k)[gid]
    ev["p"] = rng.integers(0, 2, k)[gid]
    ev["t"] = np.cumsum(rng.integers(0, 3, k))[gid]  # ~1 group per µs: tens of Mev/s
    return ev


def _time(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def bench_evt3(n_events: int = 20_000_000, repeat: int = 5, seed: int = 0,
               run_fraction: float = 0.5) -> dict:
    """Return ``{'kernel_mev_s', 'read_mev_s', 'events', 'words', 'file_bytes'}``."""
    ev = synthetic_events(n_events, seed, run_fraction)
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "bench.raw")
        write_evt3(path, ev, geometry=(1280, 720))
        got, meta = read_evt3(path)  # warm-up, JIT and check
        if not np.array_equal(got, ev):
            raise AssertionError("EVT 3.0 round trip differs")
        words = np.fromfile(path, dtype="<u2", offset=meta["data_offset"])
        out = np.empty(len(ev) + 12, dtype=EVENT_DTYPE)  # the kernel writes up to 11 slots ahead

        def kernel():
            st = EVT3.make_state(0)
            cnt = np.zeros(len(EVT3.skipped) + len(EVT3.anomalies) + 1, dtype=np.int64)
            cnt[-1] = -1
            pos, n = decode_evt3(words, 0, 0, out, 0, len(out), st, cnt, geometry_record((1280, 720)))
            assert pos == len(words) and n == len(ev)

        tk = _time(kernel, repeat)
        tr = _time(lambda: read_evt3(path), repeat)
        size = os.path.getsize(path)
    return {"kernel_mev_s": n_events / tk / 1e6, "read_mev_s": n_events / tr / 1e6,
            "events": n_events, "words": int(len(words)), "file_bytes": size}


def main() -> None:
    for frac in (0.5, 0.0):
        r = bench_evt3(run_fraction=frac)
        print(f"EVT 3.0 decode, run_fraction={frac}: kernel {r['kernel_mev_s']:.1f} Mev/s, "
              f"read_evt3 {r['read_mev_s']:.1f} Mev/s ({r['events']:,} events, "
              f"{r['words']:,} words, {r['file_bytes']:,} bytes)")


if __name__ == "__main__":
    main()
