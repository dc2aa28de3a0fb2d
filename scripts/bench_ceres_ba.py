#!/usr/bin/env python3
"""Solves the rendered BAL problems that `cargo bench -p monocle-optim` wrote (the same
perturbed starts it timed) with Ceres (`scripts/ceres_ba.cc`: intrinsics constant, two cameras
fixed, Huber 1 px, 10 LM iterations, Schur solver), and prints the time ratios to the criterion
estimates of the same run, with Ceres on one and on two threads.

    cargo bench -p monocle-optim && python3 scripts/bench_ceres_ba.py

Needs Ceres (Debian: `apt-get install libceres-dev`) and g++.
"""
import json
import pathlib
import subprocess
import sys

repo = pathlib.Path(__file__).resolve().parent.parent
target = repo / "target"
binary = target / "ceres_ba"
source = repo / "scripts" / "ceres_ba.cc"
if not binary.exists() or binary.stat().st_mtime < source.stat().st_mtime:
    flags = subprocess.run(["pkg-config", "--cflags", "eigen3"], capture_output=True, text=True).stdout.split()
    subprocess.run(["g++", "-O3", "-std=c++17", str(source), *flags, "-lceres", "-lglog", "-o", str(binary)], check=True)

print("problem                      ours ms   ceres 1t ms  ratio   ceres 2t ms  ratio   final cost ours / ceres")
for name in ["ba_rendered_window_10x1000", "ba_rendered_bal_30x3000"]:
    bal = target / "bench-data" / "optim" / f"{name}.bal"
    est = target / "criterion" / name / "new" / "estimates.json"
    if not bal.exists() or not est.exists():
        sys.exit(f"run `cargo bench -p monocle-optim` first ({bal} / {est} missing)")
    ours = json.loads(est.read_text())["median"]["point_estimate"] / 1e6
    runs = {}
    for threads in (1, 2):
        out = subprocess.run([str(binary), str(bal), "2", "10", "5", str(threads)], capture_output=True, text=True, check=True)
        runs[threads] = json.loads(out.stdout)
    header = bal.read_text().split(maxsplit=3)[:3]
    print(
        f"{name:28s} {ours:8.2f}   {runs[1]['ms']:10.2f}  {ours / runs[1]['ms']:5.2f}   {runs[2]['ms']:10.2f}  {ours / runs[2]['ms']:5.2f}"
        f"   ceres {runs[1]['initial_cost']:.1f} -> {runs[1]['final_cost']:.3f} in {runs[1]['iterations']} iterations"
        f"  ({header[0]} cameras, {header[1]} points, {header[2]} observations)"
    )
