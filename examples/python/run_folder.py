"""Runs monocle on a dataset folder (any layout `monocle run` reads) and plots the trajectory,
with the ground truth Sim(3)-aligned when the dataset has one.

    pip install ./python matplotlib
    python examples/python/run_folder.py ../shared/data/parking --out trajectory.png
"""

import argparse
import sys

import numpy as np

import monocle


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset", help="dataset folder or video file")
    parser.add_argument("--camera", help="calibration file replacing the dataset's camera")
    parser.add_argument("--config", help="pipeline config (TOML)")
    parser.add_argument("--frames", type=int, default=None, help="only the first N frames")
    parser.add_argument("--out", default="trajectory.png", help="the plot (PNG)")
    args = parser.parse_args()

    ds = monocle.open_dataset(args.dataset, camera=args.camera)
    config = monocle.Config.from_toml(args.config) if args.config else monocle.Config()
    vo = monocle.VisualOdometry(ds.camera, config)
    n = len(ds) if args.frames is None else min(args.frames, len(ds))
    print(f"{ds}: {ds.camera}")
    for i in range(n):
        r = vo.process(ds[i].image)
        if i % 50 == 0 or i == n - 1:
            print(f"frame {r.index:5d}  {r.status:13s}  tracked {r.tracked:4d}  inliers {r.inliers:4d}")
    traj = vo.trajectory()
    centres = traj[:, :3, 3]

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 6))
    gt = ds.ground_truth()
    if gt is not None:
        gt = gt[:n]
        figures = monocle.evaluate(traj, gt, align="sim3")
        print(f"ATE (Sim(3)) rmse {figures['ate']['rmse']:.4f}, scale {figures['scale']:.4f}")
        ax.plot(gt[:, 0, 3], gt[:, 2, 3], "k-", label="ground truth")
        # Sim(3)-align the estimate for the plot: the figures' scale, and Umeyama on centres.
        est = centres * figures["scale"]
        mu_e, mu_g = est.mean(axis=0), gt[:, :3, 3].mean(axis=0)
        u, _, vt = np.linalg.svd((gt[:, :3, 3] - mu_g).T @ (est - mu_e))
        d = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))])
        est = (u @ d @ vt @ (est - mu_e).T).T + mu_g
        ax.plot(est[:, 0], est[:, 2], "r-", label=f"monocle (ATE {figures['ate']['rmse']:.3f})")
    else:
        ax.plot(centres[:, 0], centres[:, 2], "r-", label="monocle")
    ax.set_xlabel("x")
    ax.set_ylabel("z")
    ax.axis("equal")
    ax.legend()
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    sys.exit(main())
