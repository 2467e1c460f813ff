#!/usr/bin/env bash
# CI stage: AddressSanitizer + UndefinedBehaviorSanitizer (+ LeakSanitizer, part of ASan) build of
# the library and every test, with clang (warnings as errors), -fno-sanitize-recover=all (the first report fails the
# test), then the suite: ctest -LE slow, the gpu label included (headless EGL on Mesa llvmpipe; LeakSanitizer
# ignores the driver's own allocations: scripts/lsan_gpu.supp), without the _tiny copies. Its own build folder
# (default build-asan/), so it never disturbs build/.
#
# Usage: scripts/ci_sanitize.sh [ctest arguments...]   e.g. scripts/ci_sanitize.sh -R faults
# Environment: SABRE_ASAN_BUILD_DIR (build folder), SABRE_JOBS (default 2),
#              SABRE_ASAN_BUILD_ONLY=<target> (configure and build that target only, no tests),
#              SABRE_ASAN_GPU=0 (leave out the gpu label; default 1: run it, on llvmpipe),
#              SABRE_ASAN_TINY=1 (also build and run the 64-nodes-per-block _tiny copies).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
"$root/scripts/deps.sh"
build=${SABRE_ASAN_BUILD_DIR:-$root/build-asan}
jobs=${SABRE_JOBS:-2}

# UBSan: every check of -fsanitize=undefined except vptr and function, which need the C++ UBSan
# runtime that the C programs linking libsabre.so (c99_version, the pkg-config consumer) lack.
# SABRE_WERROR=ON: clang's -Wall -Wextra as errors, for free (scripts/ci_werror.sh does g++).
sanitize=address,alignment,bool,builtin,bounds,enum,float-cast-overflow,integer-divide-by-zero,nonnull-attribute
sanitize=$sanitize,null,object-size,pointer-overflow,return,returns-nonnull-attribute,shift,signed-integer-overflow
sanitize=$sanitize,unreachable,vla-bound
# -O1 keeps the instrumented tests fast enough and the compile cheap; -g1 gives file:line in reports.
# -fsanitize=fuzzer-no-link adds libFuzzer's coverage instrumentation (nothing else), so that
# scripts/ci_fuzz.sh links its fuzz targets against this same libsabre.a instead of compiling the
# library a third time.
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
  -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g1" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" \
  -DCMAKE_C_FLAGS="-fno-sanitize-recover=all -fsanitize=fuzzer-no-link" \
  -DCMAKE_CXX_FLAGS="-fno-sanitize-recover=all -fsanitize=fuzzer-no-link" \
  -DSABRE_SANITIZE="$sanitize" -DSABRE_WERROR=ON -DSABRE_BUILD_TOOLS=OFF -DSABRE_BUILD_BENCH=OFF -DSABRE_BUILD_VIEWER=OFF \
  -DSABRE_PYTHON=OFF >/dev/null # an instrumented extension cannot load into a plain interpreter
if [ -n "${SABRE_ASAN_BUILD_ONLY:-}" ]; then # scripts/ci_fuzz.sh: just this target, no tests
  cmake --build "$build" --target "$SABRE_ASAN_BUILD_ONLY" --parallel "$jobs"
  exit 0
fi
# The 64-nodes-per-block copies (sabre_tiny, <test>_tiny) only with SABRE_ASAN_TINY=1: they double
# the build and the run, and CI time is bounded (docs/RELIABILITY.md).
tiny_filter=()
if [ "${SABRE_ASAN_TINY:-0}" = 1 ]; then
  cmake --build "$build" --parallel "$jobs"
else
  mapfile -t targets < <(cmake --build "$build" --target help | sed -n 's/^\.\.\. \([^ ]*\).*/\1/p' | grep -v '[/.]' \
    | grep -v -x -E '.*_tiny|all|clean|depend|edit_cache|rebuild_cache|install.*|list_install_components|test|package.*')
  cmake --build "$build" --parallel "$jobs" --target "${targets[@]}"
  tiny_filter=(-E '_tiny[._]') # also <exe>_tiny_NOT_BUILT, which ctest adds for an unbuilt test program
fi

export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:strict_string_checks=1:check_initialization_order=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-report_objects=1:suppressions=$root/scripts/lsan_gpu.supp}
exclude='slow'
if [ "${SABRE_ASAN_GPU:-1}" = 0 ]; then exclude='gpu|slow'; fi
ctest --test-dir "$build" --output-on-failure -j"$jobs" -LE "$exclude" "${tiny_filter[@]}" --timeout 900 "$@"
