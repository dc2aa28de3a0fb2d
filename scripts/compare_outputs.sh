#!/usr/bin/env bash
# Checks that a change leaves the results alone: runs the binary of a reference commit and the
# binary of the working tree on every shared sequence and on `monocle demo`, then compares
# trajectory.tum and map.ply byte for byte.
#
#   scripts/compare_outputs.sh [REF]          REF defaults to HEAD (the commit before the change)
#
# The reference binary is built in a git worktree under target/compare/ (kept between runs, so
# only what changed is rebuilt). MONOCLE_DATA names the data folder (default ../shared/data).
# Set SEQUENCES to a space-separated subset to run fewer, REF_BIN to a reference binary already
# built (skips the worktree), KEEP_REF=1 to reuse the reference outputs of the last run.
# Exits non-zero on any difference.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
ref=${1:-HEAD}
data=${MONOCLE_DATA:-$(cd .. && pwd)/shared/data}
sequences=${SEQUENCES:-"parking kitti06_first51 kitti00_first200 vamr_ex2 demo"}
work="$root/target/compare"
tree="$work/ref-tree"
mkdir -p "$work"

if [ -n "${REF_BIN:-}" ]; then
  echo "== reference: $REF_BIN"
  cp "$REF_BIN" "$work/monocle-ref"
else
  if [ ! -d "$tree" ]; then
    git worktree add --detach "$tree" "$ref" >/dev/null
  else
    git -C "$tree" checkout --quiet --detach "$(git rev-parse "$ref")"
  fi
  echo "== building the reference ($(git rev-parse --short "$ref"))"
  (cd "$tree" && CARGO_TARGET_DIR="$work/target" cargo build --release -q -p monocle)
  cp "$work/target/release/monocle" "$work/monocle-ref"
fi
echo "== building the working tree"
cargo build --release -q -p monocle
cp "$root/target/release/monocle" "$work/monocle-new"

status=0
for seq in $sequences; do
  for side in ref new; do
    out="$work/out/$side/$seq"
    if [ "$side" = ref ] && [ -n "${KEEP_REF:-}" ] && [ -f "$out/trajectory.tum" ]; then
      continue
    fi
    rm -rf "$out"
    if [ "$seq" = demo ]; then
      "$work/monocle-$side" demo --quiet --out "$out" >/dev/null
    else
      "$work/monocle-$side" run "$data/$seq" --quiet --out "$out" >/dev/null
    fi
  done
  for file in trajectory.tum map.ply; do
    if cmp -s "$work/out/ref/$seq/$file" "$work/out/new/$seq/$file"; then
      echo "same      $seq/$file"
    else
      echo "DIFFERENT $seq/$file"
      status=1
    fi
  done
done
exit $status
