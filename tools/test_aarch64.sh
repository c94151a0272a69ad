#!/usr/bin/env bash
# The library's CHOLMOD-free tests cross-compiled for aarch64 (Debian's
# g++-aarch64-linux-gnu, static) and run under qemu-user: the portable and
# scalar paths on the ISA that has neither AVX2 nor AVX-512. Not part of CI
# (each test compiles in about half a minute under the cross compiler).
#   tools/test_aarch64.sh [BUILD_DIR [TEST.cpp...]]   (default: every test listed below)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-build-aarch64}
missing=()
for p in g++-aarch64-linux-gnu qemu-user libeigen3-dev catch2; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
fi
tests=(
  tests/procrustes_test.cpp tests/procrustes/fit_rigid_test.cpp tests/procrustes/rotation2d_test.cpp
  tests/procrustes_options_test.cpp tests/simd_test.cpp tests/status_test.cpp tests/clusters_test.cpp
  tests/shape_matching_options_test.cpp tests/io/obj_test.cpp tests/mesh/checks_test.cpp
  tests/mesh/generators_test.cpp tests/detail/common/parallel_test.cpp tests/detail/common/simd_level_test.cpp
  tests/detail/common/thread_count_test.cpp tests/detail/common/worker_pool_test.cpp
  tests/detail/numerics/anderson_test.cpp tests/detail/numerics/conjugate_gradient_test.cpp
  tests/detail/numerics/symmetric_eigen_test.cpp tests/detail/numerics/union_find_test.cpp
  tests/detail/rotation/quaternion_test.cpp tests/detail/shape_matching/lattice_test.cpp
)
if (($# > 1)); then tests=("${@:2}"); fi
cxx=(aarch64-linux-gnu-g++ -std=c++17 -O2 -DNDEBUG -Wall -Wextra -Iinclude -Itests -Itests/support
     -isystem /usr/include/eigen3 "-DDEFORM_SHARED_DIR=\"$(cd .. && pwd)/shared\"")
# GCC 12's -Wmaybe-uninitialized false positive in Eigen's long double casts
# (tests/support's reference), as the x86-64-v3 bench build turns off.
cxx+=(-Wno-maybe-uninitialized)
mkdir -p "$out"
[ -f "$out/catch_main.o" ] || "${cxx[@]}" -c tests/catch_main.cpp -o "$out/catch_main.o"
failed=0
for t in "${tests[@]}"; do
  name=$(echo "${t#tests/}" | sed 's|/|_|g; s|_test\.cpp$||')
  "${cxx[@]}" -c "$t" -o "$out/$name.o"
  aarch64-linux-gnu-g++ -static "$out/catch_main.o" "$out/$name.o" -o "$out/$name" -lpthread
  if qemu-aarch64 -L /usr/aarch64-linux-gnu "$out/$name" >"$out/$name.log" 2>&1; then
    echo "passed: $name ($(tail -2 "$out/$name.log" | grep -o '[0-9]* assertions\? in [0-9]* test cases\?' || true))"
  else
    echo "FAILED: $name (see $out/$name.log)"
    failed=1
  fi
done
exit $failed
