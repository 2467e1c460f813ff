#!/usr/bin/env bash
# Builds Sabre and runs the test suite: every test except those labelled `slow` (long soak and
# property runs, meant to be run by hand: ./scripts/test.sh -L slow). Extra arguments go to ctest
# instead (e.g. -L unit, -R svo, or -LE nothing to run everything).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"

"$root/scripts/build.sh"
build_dir=${SABRE_BUILD_DIR:-build}
if [ $# -eq 0 ]; then
  set -- -LE slow
fi
ctest --test-dir "$build_dir" --output-on-failure -j2 "$@"
