#!/usr/bin/env python3
"""Times OpenCV's bare visual-odometry front end on one thread, as the speed reference
`../shared/bench/opencv_frontend.py` does: on the first 31 frames (30 frame pairs), the median
of Harris corners (goodFeaturesToTrack: 1500, quality level 0.001, at least 7 px apart,
blockSize 3, k 0.04), the median of a 4-level pyramid (buildOpticalFlowPyramid, 21x21
window), and the median of pyramidal LK forward and backward (calcOpticalFlowPyrLK, 21x21, 4
levels, 30 iterations or 0.01 px) of those corners to the next frame and back. The figure is
the sum of the three medians. No geometry, no mapping, no bundle adjustment.
Prints `opencv VERSION`, the three medians and `median_ms M` (their sum).

`monocle run --bench` runs it on the run's frames twice before and twice after the run and
divides its own figures by the fastest of those timings. On its own:

    pip install opencv-python-headless
    python3 scripts/bench_opencv_frontend.py IMAGE_FOLDER
    python3 scripts/bench_opencv_frontend.py FRAMES.u8 WIDTH HEIGHT COUNT   (raw 8-bit frames)
"""
import pathlib
import sys
import time

import cv2
import numpy as np

FRAMES = 30

cv2.setNumThreads(1)
source = pathlib.Path(sys.argv[1])
if source.is_dir():
    files = sorted(p for p in source.iterdir() if p.suffix.lower() in (".png", ".jpg", ".jpeg", ".bmp", ".pgm"))
    frames = [cv2.imread(str(p), cv2.IMREAD_GRAYSCALE) for p in files[: FRAMES + 1]]
else:
    w, h, n = (int(v) for v in sys.argv[2:5])
    n = min(n, FRAMES + 1)
    frames = list(np.fromfile(source, dtype=np.uint8, count=w * h * n).reshape(n, h, w))
if len(frames) < 2:
    sys.exit("need at least two frames")


def median_ms(f):
    times = []
    for i in range(len(frames) - 1):
        start = time.perf_counter()
        f(i)
        times.append(time.perf_counter() - start)
    return 1e3 * float(np.median(times))


def corners(image):
    return cv2.goodFeaturesToTrack(image, 1500, 0.001, 7, blockSize=3, useHarrisDetector=True, k=0.04)


win, levels = (21, 21), 3  # maxLevel 3 = 4 levels
crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 0.01)
harris = median_ms(lambda i: corners(frames[i]))
points = [corners(f) for f in frames]
pyramid = median_ms(lambda i: cv2.buildOpticalFlowPyramid(frames[i], win, levels))


def forward_backward(i):
    if points[i] is None:
        return
    nxt, _, _ = cv2.calcOpticalFlowPyrLK(frames[i], frames[i + 1], points[i], None, winSize=win, maxLevel=levels, criteria=crit)
    cv2.calcOpticalFlowPyrLK(frames[i + 1], frames[i], nxt, None, winSize=win, maxLevel=levels, criteria=crit)


lk_fb = median_ms(forward_backward)
print("opencv", cv2.__version__)
print(f"harris_gftt_ms {harris:.3f} pyramid_ms {pyramid:.3f} lk_fb_ms {lk_fb:.3f}")
print("median_ms", harris + pyramid + lk_fb)
