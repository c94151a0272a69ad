#!/usr/bin/env bash
# Compile time of a user's translation unit: bench/compile_time/*.cpp, each
# header-only and with deform::compiled's DEFORM_EXTERN_TEMPLATES, against
# Eigen's 3x3 JacobiSVD. Prints a Markdown table (seconds, peak memory; the
# median of REPEATS runs). Usage: bench/compile_time.sh [REPEATS] [CXXFLAGS...]
set -euo pipefail
cd "$(dirname "$0")/.."
repeats=${1:-3}
shift || true
flags=("-std=c++17" "-O2" "-fopenmp" "$@")
inc=(-Iinclude -isystem /usr/include/eigen3 -isystem /usr/include/suitesparse)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# one compile: "seconds kilobytes"
measure() {
  /usr/bin/time -f "%e %M" -o "$tmp/t" g++ "${flags[@]}" "${inc[@]}" "$@" -c -o "$tmp/o.o" && cat "$tmp/t"
}
median() { sort -n | awk '{a[NR]=$1} END{print a[int((NR+1)/2)]}'; }
row() {  # label, then the compiler arguments
  local label=$1
  shift
  : >"$tmp/runs"
  for _ in $(seq "$repeats"); do measure "$@" >>"$tmp/runs"; done
  local s kb
  s=$(cut -d' ' -f1 "$tmp/runs" | median)
  kb=$(cut -d' ' -f2 "$tmp/runs" | median)
  echo "$label $s $kb"
}
echo "g++ $(g++ -dumpfullversion) ${flags[*]}; $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs); median of $repeats"
{
  row jacobi_svd bench/compile_time/jacobi_svd.cpp
  for tu in shape_matching arap; do
    row "$tu" "bench/compile_time/$tu.cpp"
    row "$tu+compiled" -DDEFORM_EXTERN_TEMPLATES "bench/compile_time/$tu.cpp"
  done
} >"$tmp/rows"
base=$(awk '$1=="jacobi_svd"{print $2}' "$tmp/rows")
echo "| TU | seconds | peak memory | against JacobiSVD |"
echo "| --- | ---: | ---: | ---: |"
awk -v b="$base" '{printf "| %s | %.1f | %.2f GB | %.1fx |\n", $1, $2, $3/1048576, $2/b}' "$tmp/rows"
