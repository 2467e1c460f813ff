#!/usr/bin/env bash
# CI stage: warnings as errors. The library, tools, benchmarks and every test (not the _tiny
# copies) built with the default compiler (g++ on Debian), -Wall -Wextra -Werror (SABRE_WERROR=ON), in its own folder
# (default build-werror/). Builds only; the tests run in the other stages.
#
# Usage: scripts/ci_werror.sh   Environment: SABRE_WERROR_BUILD_DIR, SABRE_JOBS,
#        SABRE_WERROR_CXX (another compiler, e.g. clang++).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
"$root/scripts/deps.sh"
build=${SABRE_WERROR_BUILD_DIR:-$root/build-werror}
jobs=${SABRE_JOBS:-2}
extra=()
if [ -n "${SABRE_WERROR_CXX:-}" ]; then extra+=(-DCMAKE_CXX_COMPILER="$SABRE_WERROR_CXX"); fi
# -O1: the flow-based warnings (maybe-uninitialized, array-bounds, ...) need the optimiser, and it
# compiles faster than the -O3 of Release.
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE="-O1" -DCMAKE_C_FLAGS_RELEASE="-O1" \
  -DSABRE_WERROR=ON "${extra[@]}" >/dev/null
# Every target except the 64-nodes-per-block copies (sabre_tiny, <test>_tiny): the same sources
# with another SVO_ENTRIES_PER_BLOCK, so the same warnings, at twice the compile time.
mapfile -t targets < <(cmake --build "$build" --target help | sed -n 's/^\.\.\. \([^ ]*\).*/\1/p' | grep -v '[/.]' \
  | grep -v -x -E '.*_tiny|all|clean|depend|edit_cache|rebuild_cache|install.*|list_install_components|test|package.*')
cmake --build "$build" --parallel "$jobs" --target "${targets[@]}"
echo "ci_werror: no warnings (${#targets[@]} targets)"
