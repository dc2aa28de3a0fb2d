"""Calibrates the same checkerboard frames with OpenCV and compares with `monocle calibrate`.

    pip install opencv-python-headless
    monocle calibrate FRAMES --board 9x6 --square 0.04 --out cal
    python scripts/compare_opencv_calibration.py FRAMES 9x6 0.04 cal/camera.toml [--fit-k3]

Prints both cameras and the differences of fx, fy, cx, cy as a share of OpenCV's focal length.
OpenCV: findChessboardCorners, cornerSubPix (11x11 window), calibrateCamera with its default
plumb-bob coefficients with k3 fixed at 0 as monocle's default (`--fit-k3`: all five, to
compare with `monocle calibrate --k3`).
"""
import sys
import tomllib
from pathlib import Path

import cv2
import numpy as np

frames, size, square, ours = Path(sys.argv[1]), sys.argv[2], float(sys.argv[3]), sys.argv[4]
flags = 0 if '--fit-k3' in sys.argv[5:] else cv2.CALIB_FIX_K3
cols, rows = (int(v) for v in size.lower().split('x'))
folder = frames / 'images' if (frames / 'images').is_dir() else frames
files = sorted(p for p in folder.iterdir() if p.suffix.lower() in ('.png', '.jpg', '.jpeg', '.bmp'))
board = np.zeros((rows * cols, 3), np.float32)
board[:, :2] = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * square
obj, img, shape = [], [], None
for f in files:
    g = cv2.imread(str(f), cv2.IMREAD_GRAYSCALE)
    shape = g.shape[::-1]
    ok, corners = cv2.findChessboardCorners(g, (cols, rows))
    if not ok:
        continue
    corners = cv2.cornerSubPix(g, corners, (11, 11), (-1, -1),
                               (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-4))
    obj.append(board)
    img.append(corners)
rms, k, d, _, _ = cv2.calibrateCamera(obj, img, shape, None, None, flags=flags)
print(f'OpenCV: {len(obj)} of {len(files)} views, RMS {rms:.4f} px')
print(f'  fx {k[0,0]:.4f} fy {k[1,1]:.4f} cx {k[0,2]:.4f} cy {k[1,2]:.4f} d {np.ravel(d)}')
m = tomllib.load(open(ours, 'rb'))['intrinsics']
print(f'monocle: fx {m["fx"]:.4f} fy {m["fy"]:.4f} cx {m["cx"]:.4f} cy {m["cy"]:.4f}')
f = k[0, 0]
for name, a, b in [('fx', m['fx'], k[0, 0]), ('fy', m['fy'], k[1, 1]), ('cx', m['cx'], k[0, 2]), ('cy', m['cy'], k[1, 2])]:
    print(f'  {name}: {a - b:+.4f} px = {100 * (a - b) / f:+.4f} % of the focal length')
