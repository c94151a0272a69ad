#!/usr/bin/env bash
# Builds bench/compare/old_vs_new.cpp against the headers of an older revision
# and of this checkout with the same flags, then runs them interleaved
# (5 rounds), printing each round, then a table of the medians and of the
# median new/old ratio of each pair of rounds (bench/compare/summarize.py).
# Usage: bench/compare/old_vs_new.sh OLD_REV [ROUNDS]
# ARCH_FLAGS (default "-march=native -fopenmp") replaces the ISA and OpenMP
# flags: ARCH_FLAGS= measures both trees as a user's Release build gets them.
set -euo pipefail
cd "$(dirname "$0")/../.."
old=${1:?usage: bench/compare/old_vs_new.sh OLD_REV [ROUNDS]}
rounds=${2:-5}
work=$(mktemp -d)
trap 'git worktree remove --force "$work/old" >/dev/null 2>&1 || true; rm -rf "$work"' EXIT
git worktree add --detach "$work/old" "$old" >/dev/null
arch=${ARCH_FLAGS--march=native -fopenmp}
flags="-std=c++17 -O3 -DNDEBUG $arch -I/usr/include/eigen3 -I/usr/include/suitesparse -pthread"
g++ $flags -I"$work/old/include" bench/compare/old_vs_new.cpp -o "$work/old_bin" -lcholmod
g++ $flags -Iinclude bench/compare/old_vs_new.cpp -o "$work/new_bin" -lcholmod
for _ in $(seq "$rounds"); do
  "$work/old_bin" old
  "$work/new_bin" new
done | tee "$work/rounds"
python3 bench/compare/summarize.py <"$work/rounds"
