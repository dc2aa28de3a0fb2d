"""`monocle.batch`: many sequences x configs x seeds, each (sequence, config, seed) one job,
on Dask's `distributed` (a local cluster by default, a cluster by one argument) or on a local
process pool. Every job writes the run folder `monocle run` writes; the batch writes
results.csv, results.parquet and summary.html. Finished jobs are skipped on a rerun.

    import monocle.batch
    results = monocle.batch.run(["data/kitti*"], configs=["default", "configs/fast.toml"],
                                seeds=range(3), out="out/batch")

From the shell: `python -m monocle.batch SPEC.toml --out DIR [--scheduler tcp://HOST:8786]`.
docs/batch.md says how to run it on a cluster.
"""

from __future__ import annotations

import pathlib
import sys
from dataclasses import dataclass
from typing import Any, Mapping, Optional, Sequence

from .. import _monocle
from . import jobs as _jobs
from . import results as _results
from .jobs import COLUMNS, Job, content_hash
from .spec import Spec, load_spec, make_spec

__all__ = ["run", "run_spec", "load_spec", "Results", "COLUMNS"]


@dataclass
class Results:
    """What a batch did: every job's row (in job order), how many ran, were skipped as done
    by an earlier run, and failed; and the files it wrote."""

    rows: list
    ran: int
    skipped: int
    failed: int
    csv: pathlib.Path
    parquet: Optional[pathlib.Path]
    summary: pathlib.Path

    def frame(self):
        """The rows as a pandas DataFrame (the columns of results.csv)."""
        return _results.frame(self.rows)


def _dataset_names(paths: Sequence[pathlib.Path]) -> list:
    """Each dataset's label: its name, with as many parent folders as it takes to be unique."""
    names = []
    for p in paths:
        depth = 1
        while True:
            name = "/".join(p.parts[-depth:])
            clash = [q for q in paths if q != p and "/".join(q.parts[-depth:]) == name]
            if not clash or depth >= len(p.parts):
                break
            depth += 1
        names.append(name)
    return names


def plan(spec: Spec, out: pathlib.Path) -> tuple:
    """The spec's jobs, dataset by dataset, config by config, seed by seed; and each
    dataset's size in bytes, by path."""
    version = _monocle.__version__
    names = _dataset_names(list(spec.sequences))
    todo, sizes = [], {}
    for path, name in zip(spec.sequences, names):
        digest, sizes[str(path)] = content_hash(path)
        for variant in spec.configs:
            for seed in spec.seeds:
                todo.append(Job(name, str(path), digest, variant.name, variant.hash, seed, version, str(out)))
    return todo, sizes


class _Progress:
    """A one-line progress bar on stderr."""

    def __init__(self, total: int, skipped: int, enabled: bool):
        self.total, self.done, self.failed, self.enabled = total, skipped, 0, enabled
        self.skipped = skipped
        self.show()

    def step(self, row: dict) -> None:
        self.done += 1
        self.failed += row.get("status") != "ok"
        self.show()

    def show(self) -> None:
        if not self.enabled:
            return
        width = 30
        filled = width * self.done // max(self.total, 1)
        sys.stderr.write(
            f"\r[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} jobs"
            f" ({self.skipped} done before, {self.failed} failed)")
        if self.done == self.total:
            sys.stderr.write("\n")
        sys.stderr.flush()


def run_spec(spec: Spec, out, scheduler: Any = None, n_workers: Optional[int] = None,
             progress: Optional[bool] = None) -> Results:
    """Runs `spec`'s jobs into `out` (see [`run`])."""
    out = pathlib.Path(out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    todo, size = plan(spec, out)
    for variant in spec.configs:
        _jobs.write_config(out, variant)
    rows: dict = {}
    for job in todo:
        row = _jobs.finished_row(job)
        if row is not None:
            rows[job.key] = row
    # Longest first (by the dataset's bytes, a proxy for its frames), so that the last jobs to
    # finish are short ones and no worker idles long at the end.
    pending = sorted((j for j in todo if j.key not in rows), key=lambda j: -size[j.dataset_path])
    skipped = len(rows)
    bar = _Progress(len(todo), skipped, sys.stderr.isatty() if progress is None else progress)
    for job, row in _execute(pending, scheduler, n_workers):
        rows[job.key] = row
        bar.step(row)
    ordered = [rows[j.key] for j in todo]
    csv_path, parquet_path = out / "results.csv", out / "results.parquet"
    _results.write_csv(csv_path, ordered)
    wrote_parquet = _results.write_parquet(parquet_path, ordered)
    if not wrote_parquet:
        print("monocle.batch: results.parquet not written: it needs pandas and pyarrow "
              '(pip install "monocle[batch]")', file=sys.stderr)
    summary = out / "summary.html"
    _results.write_summary(summary, ordered, f"monocle batch: {out.name}")
    return Results(
        rows=ordered, ran=len(pending), skipped=skipped,
        failed=sum(r.get("status") != "ok" for r in ordered), csv=csv_path,
        parquet=parquet_path if wrote_parquet else None, summary=summary,
    )


def _execute(pending, scheduler, n_workers):
    from . import schedulers

    if not pending:
        return
    if scheduler == "processes":
        yield from schedulers.run_on_processes(pending, n_workers)
        return
    if scheduler is None:
        client, cluster = schedulers.local_cluster(n_workers)
        try:
            yield from schedulers.run_on_dask(client, pending)
        finally:
            client.close()
            cluster.close()
        return
    if isinstance(scheduler, str):
        from distributed import Client

        client = Client(scheduler)
        try:
            yield from schedulers.run_on_dask(client, pending)
        finally:
            client.close()
        return
    # A distributed.Client the caller made (and closes).
    yield from schedulers.run_on_dask(scheduler, pending)


def run(sequences, configs=None, seeds=(0,), sweep: Optional[Mapping[str, Sequence]] = None,
        scheduler: Any = None, out="out/batch", n_workers: Optional[int] = None,
        progress: Optional[bool] = None) -> Results:
    """Runs every (sequence, config, seed) and writes `out`: `runs/DATASET/CONFIG_HASH/seedN/`
    (each exactly the folder `monocle run` writes), `results.csv`, `results.parquet`,
    `summary.html`, and `jobs/KEY.json` per finished job.

    - `sequences`: dataset paths or globs, in any layout `monocle run` reads.
    - `configs`: TOML files, `"default"`, or `monocle.Config` objects (default: the defaults).
    - `seeds`: the seeds each (sequence, config) runs with.
    - `sweep`: `{"section.key": [values]}`: every config under every combination.
    - `scheduler`: None (a local Dask cluster, one single-threaded worker per core), an
      address (`"tcp://HOST:8786"`), a `distributed.Client`, or `"processes"` (a local process
      pool, no Dask).
    - `n_workers`: workers of the local cluster or pool (default: the cores).

    A job that succeeded in an earlier run into `out` (same dataset content, config text, seed
    and monocle version) is skipped; a failed one runs again. A job that fails or crashes its
    worker is a row with status "failed" and its error; the rest complete.
    """
    return run_spec(make_spec(sequences, configs, seeds, sweep), out, scheduler, n_workers, progress)
