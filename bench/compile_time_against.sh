#!/usr/bin/env bash
# Compile time of bench/compile_time/*.cpp with this checkout's headers against
# an older revision's, compiled alternately (old, new, old, new, ...) so that a
# change in the machine's load hits both alike; each TU is also set against
# Eigen's 3x3 JacobiSVD compiled in the same rounds. Prints a Markdown table of
# medians. Usage: bench/compile_time_against.sh OLD_REV [REPEATS] [CXXFLAGS...]
set -euo pipefail
cd "$(dirname "$0")/.."
old=${1:?usage: bench/compile_time_against.sh OLD_REV [REPEATS] [CXXFLAGS...]}
repeats=${2:-5}
shift 2 || shift $#
flags=("-std=c++17" "-O2" "$@")
work=$(mktemp -d)
trap 'git worktree remove --force "$work/old" >/dev/null 2>&1 || true; rm -rf "$work"' EXIT
git worktree add --detach "$work/old" "$old" >/dev/null
seconds() {  # include dir, then the compiler arguments
  local inc=$1
  shift
  /usr/bin/time -f "%e" -o "$work/t" g++ "${flags[@]}" -I"$inc" -isystem /usr/include/eigen3 \
    -isystem /usr/include/suitesparse "$@" -c -o "$work/o.o" && cat "$work/t"
}
median() { sort -n | awk '{a[NR]=$1} END{print a[int((NR+1)/2)]}'; }
tus=("jacobi_svd" "shape_matching" "shape_matching+compiled" "arap" "arap+compiled")
args_of() {
  case $1 in
    *+compiled) echo "-DDEFORM_EXTERN_TEMPLATES bench/compile_time/${1%+compiled}.cpp" ;;
    *) echo "bench/compile_time/$1.cpp" ;;
  esac
}
: >"$work/runs"
for _ in $(seq "$repeats"); do
  for tu in "${tus[@]}"; do
    # shellcheck disable=SC2046
    echo "old $tu $(seconds "$work/old/include" $(args_of "$tu"))" >>"$work/runs"
    # shellcheck disable=SC2046
    echo "new $tu $(seconds include $(args_of "$tu"))" >>"$work/runs"
  done
done
echo "g++ $(g++ -dumpfullversion) ${flags[*]}; $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs); old = $old; median of $repeats alternating compiles"
echo "| TU | old s | new s | new / old | new against JacobiSVD |"
echo "| --- | ---: | ---: | ---: | ---: |"
base=$(awk '$1=="new" && $2=="jacobi_svd"{print $3}' "$work/runs" | median)
for tu in "${tus[@]}"; do
  o=$(awk -v t="$tu" '$1=="old" && $2==t{print $3}' "$work/runs" | median)
  n=$(awk -v t="$tu" '$1=="new" && $2==t{print $3}' "$work/runs" | median)
  awk -v t="$tu" -v o="$o" -v n="$n" -v b="$base" 'BEGIN{printf "| %s | %.2f | %.2f | %.3f | %.2fx |\n", t, o, n, n/o, n/b}'
done
