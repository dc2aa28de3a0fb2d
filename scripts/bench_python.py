"""What the Python API costs per frame: the wall time of `VisualOdometry.process` called from
Python against the pipeline's own time for the same frame (FrameResult.times["total"], measured
inside Rust), on frames decoded beforehand, in the same run. The difference is the binding:
the array copy, the GIL release and the result's arrays.

    python scripts/bench_python.py ../shared/data/parking --frames 300
"""

import argparse
import statistics
import time

import monocle


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("dataset")
    parser.add_argument("--frames", type=int, default=300)
    args = parser.parse_args()
    ds = monocle.open_dataset(args.dataset)
    n = min(args.frames, len(ds))
    frames = [ds[i].image for i in range(n)]
    vo = monocle.VisualOdometry(ds.camera)
    wall, inner = [], []
    for image in frames:
        start = time.perf_counter()
        r = vo.process(image)
        wall.append(time.perf_counter() - start)
        inner.append(r.times["total"])
    ms = lambda v: 1e3 * v
    print(f"{n} frames of {args.dataset}")
    print(f"Python process(): median {ms(statistics.median(wall)):.3f} ms, mean {ms(statistics.mean(wall)):.3f} ms")
    print(f"Rust pipeline:    median {ms(statistics.median(inner)):.3f} ms, mean {ms(statistics.mean(inner)):.3f} ms")
    print(f"ratio (total Python / total Rust): {sum(wall) / sum(inner):.4f}")
    overhead = [w - i for w, i in zip(wall, inner)]
    print(f"binding overhead per frame: median {ms(statistics.median(overhead)):.3f} ms")


if __name__ == "__main__":
    main()
