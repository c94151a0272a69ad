#!/usr/bin/env bash
# Fresh Debian 12 to results: installs the dependencies, builds in Release and
# runs the main demo.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install_deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build --parallel "$(nproc)" --target deform_demo
./build/examples/deform_demo out/demo
