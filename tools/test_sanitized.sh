#!/usr/bin/env bash
# The whole test suite under AddressSanitizer + UndefinedBehaviorSanitizer.
# Built without -march=native: this also tests the portable (non-AVX) paths,
# and keeps -Wmaybe-uninitialized on (GCC 12 reports false positives inside
# its AVX-512 intrinsics only).
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build-asan}
bash tools/install_deps.sh
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDEFORM_SANITIZE=ON \
  -DDEFORM_BUILD_BENCH=OFF -DDEFORM_BUILD_EXAMPLES=OFF -DDEFORM_BUILD_COMPILED=OFF -DDEFORM_NATIVE=OFF >/dev/null
cmake --build "$build" --parallel "$(nproc)"
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir "$build" --output-on-failure --parallel "$(nproc)" -E install_consumer
