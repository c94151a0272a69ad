#!/usr/bin/env bash
# What a user's build gets, against a -march build of the same sources:
# installs deform from this checkout twice, as a user builds it (Release, no
# flags) and with -march=$NATIVE (default: native), builds bench/user_build
# against each install the same two ways, then runs the four programs
# (deform::cholmod header-only and deform::compiled, for each build) as fresh
# processes, interleaved, ROUNDS times, and prints the medians and the
# user / -march ratios (summarize.py).
#   bench/user_build/run.sh [ROUNDS] [MESH.obj]
# NATIVE=x86-64-v3 SIMD=avx2 bench/user_build/run.sh: the AVX2 side on an
# AVX-512 machine (both builds' programs run with DEFORM_SIMD=avx2, as on a
# machine without AVX-512). KEEP=DIR keeps the builds there and reuses them.
set -euo pipefail
cd "$(dirname "$0")/../.."
rounds=${1:-5}
mesh=${2:-../shared/meshes/nefertiti.obj}
native=${NATIVE:-native}
if [ -n "${KEEP:-}" ]; then
  work=$KEEP
  mkdir -p "$work"
else
  work=$(mktemp -d)
  trap 'rm -rf "$work"' EXIT
fi
build() {  # name, CXX flags ("" for none)
  local name=$1 flags=$2
  [ -x "$work/$name-app/user_bench_compiled" ] && return 0
  local set_flags=()
  [ -n "$flags" ] && set_flags=("-DCMAKE_CXX_FLAGS=$flags")
  cmake -S . -B "$work/$name-lib" -G Ninja -DCMAKE_BUILD_TYPE=Release -DDEFORM_BUILD_TESTS=OFF \
    -DDEFORM_BUILD_BENCH=OFF -DDEFORM_BUILD_EXAMPLES=OFF "${set_flags[@]}" >/dev/null
  cmake --build "$work/$name-lib" --target deform_compiled >/dev/null
  cmake --install "$work/$name-lib" --prefix "$work/$name-prefix" >/dev/null
  cmake -S bench/user_build -B "$work/$name-app" -G Ninja -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_PREFIX_PATH="$work/$name-prefix" "${set_flags[@]}" >/dev/null
  cmake --build "$work/$name-app" >/dev/null
}
echo "# building: user (Release, no flags) and -march=$native" >&2
build user ""
build "march-$native" "-march=$native"
echo "# $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs); g++ $(g++ -dumpfullversion);" \
  "-march=$native against none; DEFORM_SIMD ${SIMD:-unset}; $(nproc) CPUs; $rounds rounds"
[ -n "${SIMD:-}" ] && export DEFORM_SIMD=$SIMD
for _ in $(seq "$rounds"); do
  for b in user "march-$native"; do
    for v in header compiled; do
      "$work/$b-app/user_bench_$v" "$mesh" | sed "s/^/${b%%-*} $v /"
    done
  done
done | tee "$work/rounds" >&2
python3 bench/user_build/summarize.py <"$work/rounds"
