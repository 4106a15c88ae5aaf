"""Where jobs run: one tiny protocol, three implementations.

- :class:`SerialExecutor` runs jobs in this process, one after the other
  (``--workers 0``; the tests use it).
- :class:`PoolExecutor` is :class:`concurrent.futures.ProcessPoolExecutor`
  with ``workers`` processes (``spawn`` start method, so no solver state is
  inherited).  The default is one worker: on a 2-core machine a timing needs
  an idle core, so more than one worker measures contention as well.
- :class:`DaskExecutor` submits to a Dask distributed scheduler
  (``--dask tcp://host:8786``), or to a :class:`distributed.LocalCluster`
  it starts itself (``--dask local``, ``workers`` single-threaded worker
  processes).  Cluster workers must be able to import ``bench`` and
  ``tasking`` (same checkout, ``pip install -e .``) and read ``instances/``.

Each yields ``(job, row)`` pairs as jobs finish; a worker that dies turns its
job into an ``error`` row instead of stopping the sweep.
"""

from __future__ import annotations

import concurrent.futures as cf
import importlib
import math
import multiprocessing
from collections.abc import Callable, Iterator, Sequence
from typing import Any, Protocol

from bench.harness.runner import ERROR, Row, run_job
from bench.harness.specs import Job

RunFn = Callable[[Job], Row]


class Executor(Protocol):
    """Runs jobs and yields ``(job, row)`` as each finishes."""

    description: str

    def run(self, jobs: Sequence[Job], fn: RunFn = run_job) -> Iterator[tuple[Job, Row]]:
        """Run every job; yield results in completion order."""
        ...

    def close(self) -> None:
        """Release workers and connections."""
        ...


def failed_row(job: Job, exc: BaseException) -> Row:
    """An ``error`` row for a job whose worker failed outright."""
    spec = job.case.instance
    nan = math.nan
    return Row(
        suite=job.suite,
        case=job.case.name,
        base=job.case.base,
        variant=job.case.variant,
        family=spec.group,
        size=spec.size,
        n=spec.n,
        m=spec.m,
        horizon=spec.horizon or 0,
        commands=0,
        solver=job.solver.label,
        repeat=job.repeat,
        seed=job.seed,
        time_limit=job.time_limit,
        status=ERROR,
        objective=nan,
        bound=nan,
        gap=nan,
        proven=False,
        time_to_best=nan,
        wall_s=nan,
        solve_s=nan,
        valid=False,
        problems="",
        message=" ".join(f"worker failed: {type(exc).__name__}: {exc}".split())[:300],
        index=job.index,
    )


class SerialExecutor:
    """Every job in this process, in order."""

    description = "serial (in-process)"

    def run(self, jobs: Sequence[Job], fn: RunFn = run_job) -> Iterator[tuple[Job, Row]]:
        """Run the jobs one after the other."""
        for job in jobs:
            try:
                row = fn(job)
            except Exception as exc:  # fn is run_job (never raises) unless a test passes its own
                row = failed_row(job, exc)
            yield job, row

    def close(self) -> None:
        """Nothing to release."""


class PoolExecutor:
    """A process pool (``concurrent.futures``)."""

    def __init__(self, workers: int = 1) -> None:
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.workers = workers
        self.description = f"concurrent.futures.ProcessPoolExecutor, {workers} worker process(es), spawn"
        self._pool: cf.ProcessPoolExecutor | None = None

    def run(self, jobs: Sequence[Job], fn: RunFn = run_job) -> Iterator[tuple[Job, Row]]:
        """Submit every job to the pool; yield as they complete."""
        if self._pool is None:
            ctx = multiprocessing.get_context("spawn")
            self._pool = cf.ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx)
        futures = {self._pool.submit(fn, job): job for job in jobs}
        for fut in cf.as_completed(futures):
            job = futures[fut]
            try:
                yield job, fut.result()
            except Exception as exc:  # BrokenProcessPool, unpicklable result, ...
                yield job, failed_row(job, exc)

    def close(self) -> None:
        """Shut the pool down (cancelling jobs not started)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class DaskExecutor:
    """A Dask distributed cluster: an address, or ``"local"`` for a LocalCluster."""

    def __init__(self, address: str, workers: int = 1, *, processes: bool = True) -> None:
        dist: Any = importlib.import_module("distributed")

        self._cluster: Any = None
        if address == "local":
            self._cluster = dist.LocalCluster(
                n_workers=max(1, workers),
                threads_per_worker=1,
                processes=processes,
                dashboard_address=None,
            )
            self._client: Any = dist.Client(self._cluster)
            self.description = f"Dask LocalCluster, {max(1, workers)} worker(s) x 1 thread"
        else:
            self._client = dist.Client(address)
            n = len(self._client.scheduler_info().get("workers", {}))
            self.description = f"Dask distributed at {address} ({n} workers when connected)"

    def run(self, jobs: Sequence[Job], fn: RunFn = run_job) -> Iterator[tuple[Job, Row]]:
        """Submit every job (``pure=False``: repeats are distinct tasks); yield as they complete."""
        as_completed: Any = importlib.import_module("distributed").as_completed

        futures = {
            self._client.submit(fn, job, pure=False, key=f"bench-{job.suite}-{job.index}-{id(self)}"): job
            for job in jobs
        }
        for fut in as_completed(list(futures)):
            job = futures[fut]
            try:
                yield job, fut.result()
            except Exception as exc:  # a worker died, or the task raised
                yield job, failed_row(job, exc)

    def close(self) -> None:
        """Close the client (and the LocalCluster it started)."""
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()


def make_executor(workers: int = 1, dask: str | None = None) -> Executor:
    """The executor the CLI options ask for (``workers=0``: serial, in-process)."""
    if dask:
        return DaskExecutor(dask, workers)
    if workers == 0:
        return SerialExecutor()
    return PoolExecutor(workers)
