"""Run many independent jobs (simulate + decode + score runs, file decodes) on Dask distributed.

``run_jobs(fn, jobs, workers, scheduler, progress)`` returns ``[fn(job) for job in jobs]`` — in the
order of ``jobs``, whatever order they finish in, so a sweep's results do not depend on where or in
which order its jobs ran (every job is seeded by its own arguments). ``workers == 1`` and no
scheduler: in this process, one after the other. Else a ``dask.distributed`` cluster: a
``LocalCluster`` of ``workers`` processes (one thread each, loopback only) started for the sweep,
or the scheduler at ``scheduler`` (``tcp://HOST:PORT``; its workers need npulse installed). Without
``distributed`` installed (``pip install 'npulse[dask]'``) local sweeps fall back to a process pool.
``progress(result, done, total, eta_s)`` is called as each job finishes.
"""

from __future__ import annotations

import time
from concurrent.futures import ProcessPoolExecutor, as_completed

from npulse.protocol.errors import NpulseError


class SweepError(NpulseError):
    pass


def _have_distributed() -> bool:
    try:
        import distributed  # noqa: F401
    except ImportError:
        return False
    return True


class _Eta:
    """Remaining time: the mean wall time per finished job so far (of the sweep, with its jobs in
    parallel) times the jobs left."""

    def __init__(self, total: int):
        self.total, self.t0, self.done = total, time.perf_counter(), 0

    def tick(self) -> float:
        self.done += 1
        elapsed = time.perf_counter() - self.t0
        return elapsed / self.done * (self.total - self.done)


def run_jobs(fn, jobs: list, workers: int = 1, scheduler: str | None = None, progress=None,
             connect_timeout_s: float = 30.0) -> list:
    if workers < 1:
        raise SweepError("--jobs must be >= 1")
    jobs = list(jobs)
    out: list = [None] * len(jobs)
    eta = _Eta(len(jobs))

    def report(i, r):
        out[i] = r
        left = eta.tick()
        if progress is not None:
            progress(r, eta.done, len(jobs), left)

    if scheduler is None and workers == 1:
        for i, job in enumerate(jobs):
            report(i, fn(job))
        return out
    if scheduler is None and not _have_distributed():
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futs = {pool.submit(fn, job): i for i, job in enumerate(jobs)}
            for f in as_completed(futs):
                report(futs[f], f.result())
        return out
    if not _have_distributed():
        raise SweepError("--scheduler needs dask.distributed: pip install 'npulse[dask]'")
    from distributed import Client, LocalCluster
    from distributed import as_completed as d_completed

    cluster = None
    try:
        if scheduler is None:
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                   dashboard_address=None, memory_limit=0)
            client = Client(cluster)
        else:
            try:
                client = Client(scheduler, timeout=connect_timeout_s)
            except (OSError, TimeoutError) as exc:
                raise SweepError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
        with client:
            futs = client.map(fn, jobs, pure=False)
            index = {f.key: i for i, f in enumerate(futs)}
            for f in d_completed(futs):
                report(index[f.key], f.result())
    finally:
        if cluster is not None:
            cluster.close()
    return out


def fmt_eta(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"
