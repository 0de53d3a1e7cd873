"""pytest-benchmark of the EVT 3.0 decoder (target: >= 50 Mev/s on one core).

Run: ``.venv/bin/python -m pytest benchmarks/bench_events.py --benchmark-only``.
Or without pytest-benchmark: ``.venv/bin/python -m npulse.host.events.bench``.
"""

import numpy as np
import pytest

from npulse.host.events import EVENT_DTYPE
from npulse.host.events.bench import synthetic_events
from npulse.host.events.evt3 import EVT3, decode_evt3, read_evt3
from npulse.host.events.rawwords import geometry_record
from npulse.host.events.evt3write import write_evt3

N = 10_000_000


@pytest.fixture(scope="module", params=[0.5, 0.0], ids=["vectors", "lone"])
def recording(request, tmp_path_factory):
    ev = synthetic_events(N, seed=0, run_fraction=request.param)
    path = tmp_path_factory.mktemp("bench") / "bench.raw"
    write_evt3(path, ev, geometry=(1280, 720))
    got, meta = read_evt3(path)
    assert np.array_equal(got, ev)
    return path, meta["data_offset"]



def _rate(benchmark, n: int) -> None:
    """Mev/s of the fastest round, in the report; nothing under ``--benchmark-disable`` (no timing kept)."""
    if benchmark.stats is not None:
        benchmark.extra_info["Mev_per_s"] = n / benchmark.stats.stats.min / 1e6

def test_evt3_kernel(benchmark, recording):
    path, off = recording
    words = np.fromfile(path, dtype="<u2", offset=off)
    out = np.empty(N + 12, dtype=EVENT_DTYPE)

    def run():
        st = EVT3.make_state(0)
        cnt = np.zeros(len(EVT3.skipped) + len(EVT3.anomalies) + 1, dtype=np.int64)
        cnt[-1] = -1
        return decode_evt3(words, 0, 0, out, 0, len(out), st, cnt, geometry_record((1280, 720)))

    pos, n = benchmark(run)
    assert n == N
    _rate(benchmark, N)


def test_evt3_read_file(benchmark, recording):
    path, _ = recording
    ev, meta = benchmark(read_evt3, path)
    assert len(ev) == N
    _rate(benchmark, N)


def test_evt3_read_real_sparklers(benchmark, tmp_path):
    """The real sparklers recording, re-encoded as EVT 3.0 and tiled 20 times in time."""
    from pathlib import Path

    src = Path(__file__).resolve().parent.parent / "tests" / "data" / "events"
    from npulse.host.events import read_events
    base, _ = read_events(src / "prophesee_sparklers_evt2.raw")
    span = int(base["t"].max() - base["t"].min()) + 1
    tiles = []
    for k in range(20):
        c = base.copy()
        c["t"] += k * span
        tiles.append(c)
    ev = np.concatenate(tiles)
    path = tmp_path / "sparklers20.raw"
    write_evt3(path, ev, geometry=(640, 480))
    got, _ = benchmark(read_evt3, path)
    assert np.array_equal(got, ev)
    _rate(benchmark, len(ev))
