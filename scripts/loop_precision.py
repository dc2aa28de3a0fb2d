#!/usr/bin/env python3
"""Precision and recall of a run's loop closures against a rendered drive's exact ground truth,
and loop closure's cost per stage (the figures of docs/map.md).

    monocle render --motion loop --frames 2000 --seed 0 drive/
    monocle run drive/ --out run/
    python3 scripts/loop_precision.py drive/ run/

A loop is right when its two cameras are within 20 m of each other (the rendered ground's
texture repeats every 20.5 m: a loop it fooled would be at least that far off) and look within
30 degrees of the same way. A keyframe revisits a place when a keyframe at least 100 frames older
is within 3 m and 30 degrees of it; the recall is the share of those that closed a right loop.
"""

import csv
import json
import math
import pathlib
import sys


def poses(path):
    """Each frame's camera centre and rotation (rows), from a KITTI-style poses.txt."""
    out = []
    for line in path.read_text().split("\n"):
        if line.strip():
            v = [float(x) for x in line.split()]
            rotation = [v[0:3], v[4:7], v[8:11]]
            out.append(((v[3], v[7], v[11]), rotation))
    return out


def relative_angle(a, b):
    """Degrees of the rotation between two camera-to-world rotations."""
    trace = sum(a[i][k] * b[i][k] for i in range(3) for k in range(3))
    return math.degrees(math.acos(max(-1.0, min(1.0, (trace - 1.0) / 2.0))))


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    drive, run = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
    gt = poses(drive / "poses.txt")
    stats = json.loads((run / "stats.json").read_text())
    with open(run / "frames.csv", newline="") as f:
        keyframes = [int(r["index"]) for r in csv.DictReader(f) if r["keyframe"] == "1"]

    def apart(a, b):
        return math.dist(gt[a][0], gt[b][0])

    def turned(a, b):
        return relative_angle(gt[a][1], gt[b][1])

    loops = [l for l in stats["loops"] if not l.get("match_saved")]
    right = [l for l in loops if apart(l["frame"], l["match_frame"]) <= 20 and turned(l["frame"], l["match_frame"]) <= 30]
    revisits = [
        k for k in keyframes if any(j <= k - 100 and apart(k, j) <= 3 and turned(k, j) <= 30 for j in keyframes)
    ]
    found = {l["frame"] for l in right} & set(revisits)
    rotation_error = [abs(l["rotation_deg"] - turned(l["frame"], l["match_frame"])) for l in right]
    print(f"keyframes {len(keyframes)}, loops {len(loops)}, right {len(right)}, "
          f"precision {len(right) / max(1, len(loops)):.3f}")
    print(f"revisiting keyframes {len(revisits)}, with a loop {len(found)}, recall {len(found) / max(1, len(revisits)):.3f}")
    if loops:
        print(f"first revisit at frame {revisits[0] if revisits else '-'}, first loop at frame {loops[0]['frame']}; "
              f"cameras of a loop at most {max(apart(l['frame'], l['match_frame']) for l in loops):.2f} m apart, "
              f"rotation measured within {max(rotation_error, default=0.0):.2f} degrees of the true one")
    cost = stats.get("loop_closure_cost")
    if cost:
        n = max(1, cost["keyframes"])
        parts = ", ".join(f"{k[:-3]} {cost[k]:.0f} ms ({cost[k] / n:.2f} per keyframe)"
                          for k in ("describe_ms", "retrieve_ms", "verify_ms", "optimise_ms"))
        print(f"cost over {cost['keyframes']} keyframes: {parts}; last optimisation {stats['loop_closure_final_ms']:.0f} ms")


if __name__ == "__main__":
    main()
