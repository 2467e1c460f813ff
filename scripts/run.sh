#!/usr/bin/env bash
# Builds Sabre and runs the main job: renders the bundled default scene (procedural terrain,
# depth 9) into out/default.png. Extra arguments go to `sabre render`, e.g. --scene sphere.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"

"$root/scripts/build.sh"
build_dir=${SABRE_BUILD_DIR:-build}
mkdir -p out
"$build_dir/sabre" render out/default.png "$@"
echo "image: $root/out/default.png"
