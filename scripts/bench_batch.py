#!/usr/bin/env python3
"""The scheduling overhead of `monocle.batch`: a batch of the shared sequences x seeds on a
local Dask cluster (one single-threaded worker per core), its wall time against the sum of its
jobs' own times over the workers (the issue's bar: at most 1.15).

    python3 scripts/bench_batch.py [--seeds 2] [--workers 2] [--out DIR]

Needs `pip install "./python[batch]"` (a release build is faster but not needed: the ratio is
what counts) and MONOCLE_DATA (default ../shared/data).
"""

import argparse
import os
import pathlib
import shutil
import tempfile
import time

import monocle.batch

REPO = pathlib.Path(__file__).resolve().parents[1]
SEQUENCES = ["parking", "kitti00_first200", "vamr_ex2", "kitti06_first51"]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=2)
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    p.add_argument("--out", type=pathlib.Path, default=None)
    args = p.parse_args()
    data = pathlib.Path(os.environ.get("MONOCLE_DATA", REPO.parent / "shared" / "data"))
    sequences = [data / s for s in SEQUENCES if (data / s).is_dir()]
    out = args.out or pathlib.Path(tempfile.mkdtemp(prefix="monocle_batch_bench_"))
    if out.exists():
        shutil.rmtree(out)
    start = time.perf_counter()
    results = monocle.batch.run(sequences, seeds=range(args.seeds), out=out,
                                n_workers=args.workers, progress=False)
    wall = time.perf_counter() - start
    own = sum(r["seconds"] for r in results.rows)
    print(f"{len(results.rows)} jobs ({results.failed} failed) on {args.workers} workers: "
          f"wall {wall:.1f} s, the jobs' own times {own:.1f} s, "
          f"wall / (own / workers) = {wall / (own / args.workers):.3f}")
    for r in results.rows:
        print(f"  {r['dataset']:<18} seed {r['seed']}  {r['seconds']:.1f} s  ATE {r['ate_sim3_m']}")


if __name__ == "__main__":
    main()
