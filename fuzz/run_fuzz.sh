#!/usr/bin/env bash
# Builds the importer fuzzer with clang and runs it for a while (default 60 s) on a seed corpus
# made from the shared meshes (files under 1 MiB). Usage: fuzz/run_fuzz.sh [seconds]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
secs=${1:-60}
build=${SABRE_FUZZ_BUILD_DIR:-$root/build-fuzz}
meshes=${SABRE_MESH_DIR:-$root/../shared/data/meshes}
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
  -DSABRE_BUILD_FUZZERS=ON -DSABRE_BUILD_TESTS=OFF -DSABRE_BUILD_TOOLS=OFF -DSABRE_BUILD_BENCH=OFF -DSABRE_INSTALL=OFF
cmake --build "$build" --target fuzz_import --parallel "${SABRE_JOBS:-2}"
corpus=$build/fuzz_corpus
mkdir -p "$corpus"
if [ -d "$meshes" ]; then
  find "$meshes" \( -name '*.glb' -o -name '*.gltf' \) -size -1024k -exec cp -n {} "$corpus/" \;
fi
"$build/fuzz/fuzz_import" -max_total_time="$secs" -rss_limit_mb=2048 -timeout=20 -max_len=1048576 "$corpus"
