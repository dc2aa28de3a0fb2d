"""One job: a (sequence, config, seed), its key, and running it on a worker into its run folder
(exactly the folder `monocle run` writes) and one result row."""

from __future__ import annotations

import hashlib
import json
import math
import os
import pathlib
import re
import tempfile
import threading
import time
from dataclasses import dataclass
from typing import Any, Optional

from .. import _monocle
from .spec import ConfigVariant

# A worker runs one job at a time, on all the threads it was given: the pipeline already
# uses every thread of its pool, so two jobs on one worker would only share them.
_ONE_AT_A_TIME = threading.Lock()

# The columns of results.csv, in order.
COLUMNS = [
    "dataset", "dataset_path", "config", "config_hash", "seed", "version", "status",
    "frames", "frames_tracked", "reinitialisations", "keyframes", "ate_sim3_m",
    "ate_rotation_deg", "rpe_translation_m", "rpe_rotation_deg", "scale", "t_rel_percent",
    "r_rel_deg_per_100m", "ms_median", "ms_p90", "ms_mean", "seconds", "threads", "run_dir",
    "error", "key",
]


def content_hash(path: pathlib.Path) -> tuple:
    """The hash of a dataset's content and its size in bytes: every file under a folder
    (relative path and bytes, in sorted order), or one file's bytes; a missing path hashes as
    its name (size 0), so that its job runs (and fails with the run's message)."""
    h = hashlib.sha256()
    if path.is_file():
        files = [path]
        root = path.parent
    elif path.is_dir():
        files = sorted(p for p in path.rglob("*") if p.is_file())
        root = path
    else:
        h.update(b"missing:" + os.fsencode(path))
        return h.hexdigest()[:16], 0
    size = 0
    for f in files:
        h.update(os.fsencode(f.relative_to(root)) + b"\0")
        with open(f, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
                size += len(block)
        h.update(b"\0")
    return h.hexdigest()[:16], size


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._=-]+", "_", text).strip("_") or "x"


@dataclass(frozen=True)
class Job:
    """A sequence under one config and one seed; `key` names it across runs of the batch
    (dataset content, config text, seed and monocle's version)."""

    dataset: str
    dataset_path: str
    dataset_hash: str
    config: str
    config_hash: str
    seed: int
    version: str
    out: str

    @property
    def key(self) -> str:
        text = "\n".join([self.dataset_hash, self.config_hash, str(self.seed), self.version])
        return hashlib.sha256(text.encode()).hexdigest()[:20]

    @property
    def run_dir(self) -> pathlib.Path:
        return pathlib.Path(self.out, "runs", _slug(self.dataset), self.config_hash, f"seed{self.seed}")

    @property
    def config_file(self) -> pathlib.Path:
        return config_path(pathlib.Path(self.out), self.config_hash)

    @property
    def row_file(self) -> pathlib.Path:
        return pathlib.Path(self.out, "jobs", f"{self.key}.json")

    def base_row(self) -> dict:
        row: dict[str, Any] = {c: None for c in COLUMNS}
        row.update(
            dataset=self.dataset, dataset_path=self.dataset_path, config=self.config,
            config_hash=self.config_hash, seed=self.seed, version=self.version,
            run_dir=os.path.relpath(self.run_dir, self.out), key=self.key,
        )
        return row


def config_path(out: pathlib.Path, config_hash: str) -> pathlib.Path:
    return out / "configs" / f"{config_hash}.toml"


def write_atomic(path: pathlib.Path, text: str) -> None:
    """Writes `text` beside `path` and renames it into place: a reader (or a rerun after a
    crash) sees the whole file or none."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_config(out: pathlib.Path, variant: ConfigVariant) -> None:
    path = config_path(out, variant.hash)
    if not path.is_file() or path.read_text() != variant.toml:
        write_atomic(path, variant.toml)


def _finite(x: Any) -> Optional[float]:
    return float(x) if isinstance(x, (int, float)) and math.isfinite(x) else None


def figures(run_dir: pathlib.Path) -> dict:
    """The row's figures from a finished run folder: stats.json, and eval.json when the
    sequence has ground truth."""
    stats = json.loads((run_dir / "stats.json").read_text())
    per_frame = stats.get("ms_per_frame", {})
    frames = stats.get("frames") or 0
    row = {
        "frames": frames,
        "frames_tracked": stats.get("frames_tracked"),
        "reinitialisations": stats.get("reinitialisations"),
        "keyframes": stats.get("keyframes"),
        "ms_median": _finite(per_frame.get("median_ms")),
        "ms_p90": _finite(per_frame.get("p90_ms")),
        "ms_mean": _finite(per_frame.get("total_ms", math.nan) / frames) if frames else None,
    }
    eval_file = run_dir / "eval.json"
    if eval_file.is_file():
        e = json.loads(eval_file.read_text())
        ate, rpe = e.get("ate", {}), e.get("rpe_1_frame", {})
        row.update(
            ate_sim3_m=_finite(ate.get("rmse")),
            ate_rotation_deg=_finite(ate.get("rotation_rmse_deg")),
            rpe_translation_m=_finite(rpe.get("translation_rmse")),
            rpe_rotation_deg=_finite(rpe.get("rotation_rmse_deg")),
            scale=_finite(e.get("scale")),
            t_rel_percent=_finite(e.get("t_rel_percent")),
            r_rel_deg_per_100m=_finite(e.get("r_rel_deg_per_100")),
        )
    return row


def execute(job: Job, threads: Optional[int] = None) -> dict:
    """Runs `job` (one at a time per process, on `threads` threads, default 1) and returns its
    row; a failure is a row with status "failed" and the error, never an exception. The row
    is also written to `out/jobs/KEY.json`, which marks the job done for a rerun."""
    threads = max(1, int(threads or 1))
    with _ONE_AT_A_TIME:
        start = time.perf_counter()
        row = job.base_row()
        row["threads"] = threads
        try:
            _monocle.run_folder(
                job.dataset_path, str(job.run_dir), config=str(job.config_file),
                seed=job.seed, threads=threads,
            )
            row.update(figures(job.run_dir))
            row["status"] = "ok"
        except Exception as e:  # every failure is the row's, not the batch's
            row["status"] = "failed"
            row["error"] = f"{type(e).__name__}: {e}" if not isinstance(e, ValueError) else str(e)
        row["seconds"] = time.perf_counter() - start
    write_atomic(job.row_file, json.dumps(row, indent=1) + "\n")
    return row


def failed_row(job: Job, error: str) -> dict:
    """The row of a job whose worker died or that the scheduler could not run."""
    row = job.base_row()
    row.update(status="failed", error=error)
    write_atomic(job.row_file, json.dumps(row, indent=1) + "\n")
    return row


def finished_row(job: Job) -> Optional[dict]:
    """The row a previous run of the batch left for `job`, if it succeeded (a failed job is
    run again: its cause may be gone)."""
    try:
        row = json.loads(job.row_file.read_text())
    except (OSError, ValueError):
        return None
    if row.get("status") == "ok" and row.get("key") == job.key and (job.run_dir / "stats.json").is_file():
        return row
    return None
