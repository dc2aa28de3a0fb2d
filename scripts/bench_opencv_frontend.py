#!/usr/bin/env python3
"""Times OpenCV's bare visual-odometry front end per frame, on one thread: Harris corners
(goodFeaturesToTrack: at most 1500, at least 7 px apart, quality level 0.01, as
`bench_opencv_tracking.py`; on KITTI that leaves about 500), the next frame's pyramid
(buildOpticalFlowPyramid) and pyramidal LK forward and backward (calcOpticalFlowPyrLK, 21x21
window, 4 levels, 30 iterations or 0.01 px). No geometry, no mapping, no bundle adjustment.
Prints `opencv VERSION` and `median_ms M` (the median over the frame pairs).

`monocle run --bench` runs it on the run's frames before and after the run and divides its
own median by the fastest of those timings. On its own:

    pip install opencv-python-headless
    python3 scripts/bench_opencv_frontend.py IMAGE_FOLDER
    python3 scripts/bench_opencv_frontend.py FRAMES.u8 WIDTH HEIGHT COUNT   (raw 8-bit frames)
"""
import pathlib
import sys
import time

import cv2
import numpy as np

cv2.setNumThreads(1)
source = pathlib.Path(sys.argv[1])
if source.is_dir():
    files = sorted(p for p in source.iterdir() if p.suffix.lower() in (".png", ".jpg", ".jpeg", ".bmp", ".pgm"))
    frames = [cv2.imread(str(p), cv2.IMREAD_GRAYSCALE) for p in files]
else:
    w, h, n = (int(v) for v in sys.argv[2:5])
    frames = np.fromfile(source, dtype=np.uint8, count=w * h * n).reshape(n, h, w)
if len(frames) < 2:
    sys.exit("need at least two frames")

win, levels = (21, 21), 3  # maxLevel 3 = 4 levels
crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 0.01)
times = []
for a, b in zip(frames[:-1], frames[1:]):
    start = time.perf_counter()
    pts = cv2.goodFeaturesToTrack(a, 1500, 0.01, 7, blockSize=3, useHarrisDetector=True, k=0.04)
    cv2.buildOpticalFlowPyramid(b, win, levels, withDerivatives=True)
    if pts is not None:
        nxt, _, _ = cv2.calcOpticalFlowPyrLK(a, b, pts, None, winSize=win, maxLevel=levels, criteria=crit)
        cv2.calcOpticalFlowPyrLK(b, a, nxt, None, winSize=win, maxLevel=levels, criteria=crit)
    times.append(time.perf_counter() - start)
print("opencv", cv2.__version__)
print("median_ms", float(np.median(times)) * 1e3)
