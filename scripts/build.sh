#!/usr/bin/env bash
# Shared by run.sh and test.sh: install missing packages, configure (Release) and build into build/.
# Extra arguments go to the CMake configure step (e.g. -DSABRE_WERROR=ON).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"

"$root/scripts/deps.sh"
build_dir=${SABRE_BUILD_DIR:-build}
jobs=${SABRE_JOBS:-$(nproc 2>/dev/null || echo 2)}
cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release "$@"
cmake --build "$build_dir" --parallel "$jobs"
