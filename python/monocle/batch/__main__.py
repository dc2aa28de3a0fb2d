"""`python -m monocle.batch SPEC.toml --out DIR [--scheduler tcp://HOST:8786 | processes]`."""

import argparse
import sys

from . import load_spec, run_spec


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m monocle.batch",
        description="Run every (sequence, config, seed) of a spec on Dask (a local cluster "
        "by default) and write results.csv, results.parquet and summary.html.")
    p.add_argument("spec", help="the batch's TOML spec (sequences, configs, seeds, [sweep])")
    p.add_argument("--out", required=True, help="output folder (a rerun skips finished jobs)")
    p.add_argument("--scheduler", default=None,
                   help='a Dask scheduler address (tcp://HOST:8786), or "processes" for a '
                   "local process pool without Dask; default: a local Dask cluster")
    p.add_argument("--workers", type=int, default=None,
                   help="workers of the local cluster or pool (default: the cores)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    args = p.parse_args(argv)
    try:
        spec = load_spec(args.spec)
    except ValueError as e:
        print(f"monocle.batch: error: {e}", file=sys.stderr)
        return 2
    results = run_spec(spec, args.out, args.scheduler, args.workers,
                       progress=False if args.quiet else None)
    print(f"{len(results.rows)} jobs: {results.ran} ran, {results.skipped} done before, "
          f"{results.failed} failed -> {results.csv}, {results.summary}")
    return 1 if results.failed else 0


if __name__ == "__main__":
    sys.exit(main())
