#!/usr/bin/env bash
# Fresh Debian 12 to results: installs the dependencies, builds in Release and
# runs the main demo: ARAP bends and twists a generated bar, a shape-matching
# soft body drops onto the ground, a point cloud is aligned. The OBJ frames
# land in out/ (open them in any mesh viewer).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install_deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
demos=(align_point_clouds bend_bar drop_soft_body)
# deform_compiled too: `cmake --install build` installs it, so it must be built.
cmake --build build --parallel "$(nproc)" --target "${demos[@]}" deform-arap deform-drop deform_compiled
echo
echo "== fit_rigid: aligning two point clouds"
./build/examples/align_point_clouds
echo
echo "== ARAP: bending and twisting a bar"
./build/examples/bend_bar out/bar
echo
echo "== shape matching: dropping a soft body"
./build/examples/drop_soft_body out/drop
echo
echo "Results: out/bar/*.obj (ARAP frames), out/drop/*.obj (soft-body frames)."
echo "Deform your own mesh: ./build/apps/deform-arap --help; drop it as a soft body: ./build/apps/deform-drop --help"
