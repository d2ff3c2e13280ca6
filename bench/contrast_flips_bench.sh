#!/usr/bin/env bash
# bench/contrast_flips_bench.sh REF_TREE [NEW_TREE]
#
# Builds bench/contrast_flips_bench.cpp against the paired-contrast sources of two source trees
# (analysis/paired_contrast.cpp, analysis/contrast_flip_tables.{hpp,cpp}, include/wamsep/...; the
# rest is header-only Eigen and fmt) with the project's release flags, and runs the two binaries
# alternately, twice: milliseconds of CPU per paired_contrast call, the minimum over repeats, and
# the p-values (which must be equal). NEW_TREE defaults to this checkout. A tree can be made from a
# commit with `git worktree add` or `git archive COMMIT | tar -x -C DIR`.
#
# example: git archive 45a15b0 | tar -x -C /tmp/main-tree && bench/contrast_flips_bench.sh /tmp/main-tree
set -eu
if [ $# -lt 1 ]; then
  echo "usage: $0 REF_TREE [NEW_TREE]" >&2
  exit 2
fi
ROOT=$(cd "$(dirname "$0")/.." && pwd)
REF=$(realpath "$1")
NEW=$(realpath "${2:-$ROOT}")
work=$(mktemp -d -t contrast_flips.XXXXXX)
trap 'rm -rf "$work"' EXIT
for side in ref new; do
  tree=$REF
  [ "$side" = new ] && tree=$NEW
  ${CXX:-g++} -std=c++20 -O2 -DNDEBUG -march=native -DEIGEN_MAX_ALIGN_BYTES=64 -I"$tree" -I"$tree/include" -I/usr/include/eigen3 \
    "$ROOT/bench/contrast_flips_bench.cpp" "$tree/analysis/paired_contrast.cpp" "$tree/analysis/contrast_flip_tables.cpp" \
    -lfmt -o "$work/$side"
done
for round in 1 2; do
  for side in ref new; do
    echo "round $round, $side ($([ "$side" = ref ] && echo "$REF" || echo "$NEW")):"
    "$work/$side"
  done
done
