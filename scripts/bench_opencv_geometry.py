#!/usr/bin/env python3
"""Times OpenCV on the correspondences that `cargo bench -p monocle-geometry` wrote to
target/bench-data/geometry/, with the same RANSAC settings, and prints the ratios to the
criterion estimates of the same run (target/criterion/*/new/estimates.json).

    cargo bench -p monocle-geometry && python3 scripts/bench_opencv_geometry.py
"""
import json
import pathlib
import time

import cv2
import numpy as np

root = pathlib.Path(__file__).resolve().parent.parent / "target"
data = root / "bench-data" / "geometry"
f, cx, cy = np.loadtxt(data / "camera.csv", delimiter=",")
K = np.array([[f, 0, cx], [0, f, cy], [0, 0, 1]], dtype=np.float64)
ess = np.loadtxt(data / "essential.csv", delimiter=",")
pnp = np.loadtxt(data / "pnp.csv", delimiter=",")
x1, x2 = ess[:, :2].copy(), ess[:, 2:].copy()
obj, img = pnp[:, :3].copy(), pnp[:, 3:].copy()
cv2.setNumThreads(1)


def timeit(fn, reps):
    fn()
    best = []
    for _ in range(5):
        t = time.perf_counter()
        for _ in range(reps):
            fn()
        best.append((time.perf_counter() - t) / reps)
    return float(np.median(best)) * 1e6  # microseconds


def essential():
    return cv2.findEssentialMat(x1, x2, K, method=cv2.RANSAC, prob=0.999, threshold=1.0, maxIters=1000)


def relative_pose():
    e, mask = essential()
    return cv2.recoverPose(e, x1, x2, K, mask=mask)


def p3p():
    return cv2.solvePnPRansac(obj, img, K, None, iterationsCount=1000, reprojectionError=2.0,
                              confidence=0.999, flags=cv2.SOLVEPNP_P3P)


def refine():
    ok, rvec, tvec, inl = p3p()
    idx = inl[:300, 0]
    return cv2.solvePnPRefineLM(obj[idx], img[idx], K, None, rvec.copy(), tvec.copy())


def triangulate():
    # OpenCV's linear triangulation of 1000 normalised points between two cameras.
    P1 = np.hstack([np.eye(3), np.zeros((3, 1))])
    P2 = np.hstack([np.eye(3), np.array([[-0.9], [0.05], [0.3]])])
    return cv2.triangulatePoints(P1, P2, tri1, tri2)


rng = np.random.default_rng(0)
tri1 = rng.uniform(-0.5, 0.5, (2, 1000))
tri2 = tri1 + 0.01

e, mask = essential()
print(f"opencv findEssentialMat: {int(mask.sum())} inliers")
rows = [
    ("essential_ransac_500", "findEssentialMat (RANSAC, 1 px, 0.999)", timeit(essential, 20)),
    ("relative_pose_500", "findEssentialMat + recoverPose", timeit(relative_pose, 20)),
    ("p3p_ransac_500", "solvePnPRansac(SOLVEPNP_P3P, 2 px, 0.999)", timeit(p3p, 20)),
    ("refine_pose_300", "solvePnPRefineLM on 300 inliers (plus the P3P RANSAC to get them)", timeit(refine, 20) - timeit(p3p, 20)),
    ("triangulate_linear_1000", "triangulatePoints, 1000 points", timeit(triangulate, 50)),
]
print(f"{'benchmark':28} {'monocle µs':>12} {'opencv µs':>12} {'ratio':>7}  opencv call")
for name, what, cv_us in rows:
    est = root / "criterion" / name / "new" / "estimates.json"
    ours = json.loads(est.read_text())["median"]["point_estimate"] / 1e3 if est.exists() else float("nan")
    print(f"{name:28} {ours:12.1f} {cv_us:12.1f} {ours / cv_us:7.2f}  {what}")
