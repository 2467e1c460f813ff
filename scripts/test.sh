#!/usr/bin/env bash
# Builds Sabre and runs the whole test suite. Extra arguments go to ctest (e.g. -L unit, -R svo).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"

"$root/scripts/build.sh"
build_dir=${SABRE_BUILD_DIR:-build}
ctest --test-dir "$build_dir" --output-on-failure -j2 "$@"
