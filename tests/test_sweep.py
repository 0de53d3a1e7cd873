"""Sweeps on Dask distributed (host/sweep.py): a real LocalCluster of worker processes on loopback;
results identical to a serial run, in job order, with progress for every job."""

from __future__ import annotations

import json
import operator
import socket

import pytest

distributed = pytest.importorskip("distributed")

from npulse.host.sweep import SweepError, run_jobs  # noqa: E402

from test_cli import npulse  # noqa: E402


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None, memory_limit=0) as c:
        yield c


def test_results_in_job_order_with_progress(cluster):
    seen = []
    out = run_jobs(operator.neg, list(range(20)), scheduler=cluster.scheduler_address,
                   progress=lambda r, done, total, eta: seen.append((done, total)))
    assert out == [-i for i in range(20)]
    assert [d for d, _ in seen] == list(range(1, 21)) and {t for _, t in seen} == {20}


def _runs(stdout):
    rows = [json.loads(x) for x in stdout.splitlines()]
    return [(r["scenario"], r["SAR"], r["MAR"], [{k: v for k, v in x.items() if k not in ("sim_s", "decode_s")}
                                                 for x in r["runs"]]) for r in rows]


def test_eval_on_a_dask_scheduler_equals_serial(cluster):
    args = ("eval", "outdoor-d3", "indoor-dark", "--seeds", "2", "--duration", "1.0", "--json")
    serial = npulse(*args).stdout
    on_dask = npulse(*args, "--scheduler", cluster.scheduler_address)
    assert _runs(on_dask.stdout) == _runs(serial)
    assert "ETA" in on_dask.stderr and "[4/4" in on_dask.stderr


def test_unreachable_scheduler_is_a_clear_error():
    with socket.socket() as s:  # a loopback port with nothing listening
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(SweepError, match=f"127.0.0.1:{port}"):
        run_jobs(operator.neg, [1], scheduler=f"tcp://127.0.0.1:{port}", connect_timeout_s=3)


def test_batch_decode_on_dask_equals_one_file_at_a_time(cluster, tmp_path):
    files = []
    for seed in (0, 1):
        f = tmp_path / f"run{seed}.raw"
        npulse("simulate", "indoor-dark", "--seed", str(seed), "--duration", "0.8", "-o", str(f))
        files.append(str(f))
    cb = ("--codebook", "codebooks/paper-90.yaml", "--json")
    single = "".join(npulse("decode", f, *cb).stdout for f in files)
    batch = npulse("decode", *files, *cb, "--scheduler", cluster.scheduler_address)
    assert batch.stdout == single
    assert "decoded 2/2 files" in batch.stderr
