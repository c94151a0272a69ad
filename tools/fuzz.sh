#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (+ASan +UBSan) and runs each for a
# fixed time, growing its corpus in a scratch copy. Findings (crash-*, timeout-*)
# land in out/fuzz/<target>/; turn each into a corpus file + regression test.
# Usage: tools/fuzz.sh [seconds-per-target] [target ...]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
shift || true
bash tools/install_deps.sh
build=build-fuzz
CXX=clang++ cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDEFORM_FUZZ=ON \
  -DDEFORM_BUILD_BENCH=OFF -DDEFORM_BUILD_EXAMPLES=OFF -DDEFORM_NATIVE=OFF >/dev/null
targets=("$@")
if ((${#targets[@]} == 0)); then
  for f in fuzz/fuzz_*.cpp; do targets+=("$(basename "$f" .cpp)"); done
fi
cmake --build "$build" --parallel "$(nproc)" --target "${targets[@]}"
mkdir -p out/fuzz
for t in "${targets[@]}"; do
  name=${t#fuzz_}
  work=out/fuzz/$name
  mkdir -p "$work/corpus"
  cp -n fuzz/corpus/"$name"/* "$work/corpus/" 2>/dev/null || true
  echo "[fuzz] $t for ${seconds}s" >&2
  rc=0
  (cd "$work" && "../../../$build/fuzz/$t" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
     -print_final_stats=1 corpus > log.txt 2>&1) || rc=$?
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$work/log.txt" | grep -o '[0-9]*$' || echo 0)
  findings=$(ls "$work" | grep -c -E '^(crash|timeout|leak|oom)-' || true)
  echo "[fuzz] $t: ${runs} executions, exit ${rc}, findings in $work: ${findings}" >&2
  echo "$t,$seconds,$runs,$rc,$findings" >> out/fuzz/summary.csv
done
