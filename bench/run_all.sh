#!/usr/bin/env bash
# Builds the benchmarks in Release, runs every bench binary, then every peer
# script (PyPI libigl, when installed), then regenerates every chart and the
# before-and-after renders (bench/render_deformations.py).
# Usage: bench/run_all.sh [--quick|--full] [--out DIR]   (default DIR: docs/results)
# Sizes: --quick is a smoke run (minutes); the default finishes in under 15
# minutes on 2 cores; --full goes up to 1M vertices.
# bench_soak (memory and finiteness over long runs) runs its full soak (1000
# ARAP solves at 100k vertices, 10^5 steps per shape-matching integrator, about
# 10 minutes) only with --full; --quick and the default run its quick soak.
set -euo pipefail
cd "$(dirname "$0")/.."
size=""
out=docs/results
while (($#)); do
  case "$1" in
    --quick|--full) size=$1 ;;
    --out) out=$2; shift ;;
    -h|--help) sed -n '2,/^set /{/^#/s/^# \{0,1\}//p}' "$0"; exit 0 ;;
    *) echo "usage: bench/run_all.sh [--quick|--full] [--out DIR]" >&2; exit 2 ;;
  esac
  shift
done
mkdir -p "$out"
bash tools/install_deps.sh
build=build-bench
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DDEFORM_BUILD_TESTS=OFF >/dev/null
cmake --build "$build" --parallel "$(nproc)"
start=$(date +%s)
for exe in "$build"/bench/bench_*; do
  [ -x "$exe" ] || continue
  args=$size
  if [ "$(basename "$exe")" = bench_soak ] && [ "$size" != --full ]; then args=--quick; fi
  echo "[bench] $(basename "$exe") $args" >&2
  "$exe" $args --out "$out"
done
# Peers: python3 with PyPI libigl (pip install libigl). Skipped with a note if absent.
if python3 -c "import igl" 2>/dev/null; then
  for py in bench/peer_*.py; do
    [ -f "$py" ] || continue
    echo "[peer] $(basename "$py") $size" >&2
    python3 "$py" $size --out "$out"
  done
else
  echo "[peer] skipped: PyPI libigl is not installed for python3 (pip install libigl)" >&2
  echo "libigl not installed; peer measurements skipped" > "$out/peers_skipped.txt"
fi
plot_python=/usr/bin/python3
"$plot_python" -c "import matplotlib" 2>/dev/null || plot_python=python3
for py in bench/plot_*.py; do
  [ -f "$py" ] || continue
  echo "[chart] $(basename "$py")" >&2
  "$plot_python" "$py" --out "$out"
done
echo "[render] render_deformations.py" >&2
"$plot_python" bench/render_deformations.py --bin "$build/apps" --out "$out"
echo "[bench] done in $(( $(date +%s) - start )) s; results and charts in $out" >&2
