#!/usr/bin/env python3
"""Times OpenCV's pyramid, pyramidal LK and Harris detection on the KITTI frames and points
that `cargo bench -p monocle-tracking -p monocle-features` used, and prints the ratios to the
criterion estimates of the same run.

    cargo bench -p monocle-features -p monocle-tracking && python3 scripts/bench_opencv_tracking.py
"""
import json
import pathlib
import time

import cv2
import numpy as np

root = pathlib.Path(__file__).resolve().parent.parent / "target"
lines = (root / "bench-data" / "tracking" / "points.csv").read_text().splitlines()
f0, f1 = lines[0][2:], lines[1][2:]
pts = np.array([[float(v) for v in l.split(",")] for l in lines[2:]], dtype=np.float32).reshape(-1, 1, 2)
a = cv2.imread(f0, cv2.IMREAD_GRAYSCALE)
b = cv2.imread(f1, cv2.IMREAD_GRAYSCALE)
win, levels = (21, 21), 3  # maxLevel 3 = 4 levels
crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 0.01)
print(f"OpenCV {cv2.__version__}, {cv2.getNumThreads()} threads, {len(pts)} points, frames {a.shape[1]}x{a.shape[0]}")


def timeit(fn, reps=20):
    fn()
    runs = []
    for _ in range(7):
        t = time.perf_counter()
        for _ in range(reps):
            fn()
        runs.append((time.perf_counter() - t) / reps)
    return float(np.median(runs)) * 1e6


def pyramid():
    return cv2.buildOpticalFlowPyramid(a, win, levels, withDerivatives=True)


# The Python binding does not take prebuilt pyramids: calcOpticalFlowPyrLK builds both.
def lk():
    return cv2.calcOpticalFlowPyrLK(a, b, pts, None, winSize=win, maxLevel=levels, criteria=crit)


def lk_fb():
    nxt, st, _ = lk()
    back, st2, _ = cv2.calcOpticalFlowPyrLK(b, a, nxt, None, winSize=win, maxLevel=levels, criteria=crit)
    return (np.linalg.norm(back - pts, axis=2) < 1.0) & (st == 1) & (st2 == 1)


def harris():
    return cv2.goodFeaturesToTrack(a, 1500, 0.01, 7, blockSize=3, useHarrisDetector=True, k=0.04)


nxt, st, _ = lk()
print(f"opencv tracked {int(st.sum())} without and {int(lk_fb().sum())} with the forward-backward check; goodFeaturesToTrack: {len(harris())} corners")
def ours(name):
    est = root / "criterion" / name / "new" / "estimates.json"
    return json.loads(est.read_text())["median"]["point_estimate"] / 1e3 if est.exists() else float("nan")


pyr = ours("pyramid_4_kitti")
rows = [
    ("pyramid (1 frame)", pyr, "buildOpticalFlowPyramid(withDerivatives)", timeit(pyramid)),
    ("2 pyramids + KLT", 2 * pyr + ours("klt_1500_kitti"), "calcOpticalFlowPyrLK(img, img)", timeit(lk)),
    ("2 pyramids + KLT + back", 2 * pyr + ours("klt_fb_1500_kitti"), "calcOpticalFlowPyrLK forward + backward", timeit(lk_fb)),
    ("harris 1500 strongest", ours("harris_strongest_1500_kitti"), "goodFeaturesToTrack(1500, 0.01, 7, Harris)", timeit(harris)),
    ("harris grid 4x8", ours("harris_grid_4x8_kitti"), "goodFeaturesToTrack(1500, 0.01, 7, Harris)", timeit(harris)),
]
print(f"{'benchmark':30} {'monocle µs':>11} {'opencv µs':>11} {'ratio':>7}  opencv call")
for name, us, what, cv_us in rows:
    print(f"{name:30} {us:11.1f} {cv_us:11.1f} {us / cv_us:7.2f}  {what}")
