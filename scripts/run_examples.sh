#!/usr/bin/env bash
# Runs every example once on a rendered dataset in the layout it reads: the check that the
# examples work as their doc comments say, not only compile.
#
#   scripts/run_examples.sh [TARGET_DIR]   # the profile folder holding monocle and examples/
#                                          # (default target/debug, as `cargo test` leaves it)
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/debug}
if [ ! -x "$bin/monocle" ] || [ ! -d "$bin/examples" ]; then
  cargo build -q -p monocle --bins --examples
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
render() { "$bin/monocle" render --quiet --frames 40 "$@" >/dev/null; }
render "$work/folder"
render --layout euroc "$work/euroc"
render --layout tum-rgbd "$work/rgbd_dataset_freiburg1_xyz"
render --layout ros2 "$work/bag"
render --layout video "$work/video"
run() {
  local name=$1; shift
  echo "== example $name $*"
  "$bin/examples/$name" "$@" | tail -n 3
}
run kitti "$work/folder"
run malaga "$work/folder"
run euroc "$work/euroc"
run tum "$work/rgbd_dataset_freiburg1_xyz"
run ros2_bag "$work/bag"
run video "$work/video/clip.mkv" "$work/video/K.txt"
run streaming "$work/folder"
run klt_only "$work/folder"
echo "== every example ran"
