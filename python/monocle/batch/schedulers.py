"""Where jobs run: a local Dask cluster (the default), an existing Dask scheduler or client, or
a local process pool without Dask (`"processes"`). Each yields (job, row) as jobs finish."""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import os
from typing import Any, Iterator, Optional, Sequence

from . import jobs as jobs_mod
from .jobs import Job

# Dask workers started with `--resources monocle=1` run one monocle job at a time, with all
# their threads; others get one job per thread slot, serialised in the worker process.
RESOURCE = "monocle"


def _on_dask_worker(job: Job) -> dict:
    """The task: the job on this worker, with the worker's thread count."""
    from distributed import get_worker

    return jobs_mod.execute(job, threads=get_worker().state.nthreads)


def _describe(exc: BaseException) -> str:
    name = type(exc).__name__
    if name == "KilledWorker":
        return "the worker running this job died (KilledWorker): the job crashed its process"
    return f"{name}: {exc}"


def run_on_dask(client: Any, todo: Sequence[Job]) -> Iterator[tuple]:
    from distributed import as_completed

    workers = client.scheduler_info().get("workers", {}).values()
    resources = (
        {RESOURCE: 1}
        if workers and all(RESOURCE in (w.get("resources") or {}) for w in workers)
        else None
    )
    futures = {}
    for job in todo:
        # pure=False: a job reads files that may change between batches; its key is ours.
        f = client.submit(_on_dask_worker, job, key=f"monocle-{job.key}", pure=False,
                          resources=resources, retries=0)
        futures[f] = job
    for f in as_completed(futures):
        job = futures[f]
        try:
            yield job, f.result()
        except Exception as e:  # a dead worker or a lost task: the job's row says so
            yield job, jobs_mod.failed_row(job, _describe(e))


def local_cluster(n_workers: Optional[int]):
    """A local Dask cluster: one single-threaded worker process per core."""
    from distributed import Client, LocalCluster

    n = n_workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                           dashboard_address=None)
    return Client(cluster), cluster


def run_on_processes(todo: Sequence[Job], n_workers: Optional[int]) -> Iterator[tuple]:
    """A local process pool (no Dask): one single-threaded job per process. A job that kills
    its process breaks the pool; the jobs it took down with it run again in a new one, and a
    job in flight at two such breaks is the culprit's: its row is failed."""
    n = n_workers or os.cpu_count() or 1
    context = multiprocessing.get_context("spawn")
    pending = list(todo)
    breaks: dict = {}
    while pending:
        retry = []
        with concurrent.futures.ProcessPoolExecutor(max_workers=n, mp_context=context) as pool:
            futures = {pool.submit(jobs_mod.execute, job, 1): job for job in pending}
            for f in concurrent.futures.as_completed(futures):
                job = futures[f]
                try:
                    yield job, f.result()
                except concurrent.futures.process.BrokenProcessPool:
                    breaks[job.key] = breaks.get(job.key, 0) + 1
                    if breaks[job.key] >= 2:
                        yield job, jobs_mod.failed_row(
                            job, "the process running this job died: the job crashed its process")
                    else:
                        retry.append(job)
                except Exception as e:
                    yield job, jobs_mod.failed_row(job, _describe(e))
        # After a break, one job at a time: the next break names its job.
        pending, n = retry, 1
