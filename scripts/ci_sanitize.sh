#!/usr/bin/env bash
# CI stage: AddressSanitizer + UndefinedBehaviorSanitizer (+ LeakSanitizer, part of ASan) build of
# the library and every test, with clang (warnings as errors), -fno-sanitize-recover=all (the first report fails the
# test), then the whole non-GPU suite: ctest -LE 'gpu|slow'. Its own build folder (default
# build-asan/), so it never disturbs build/.
#
# Usage: scripts/ci_sanitize.sh [ctest arguments...]   e.g. scripts/ci_sanitize.sh -R faults
# Environment: SABRE_ASAN_BUILD_DIR (build folder), SABRE_JOBS (default 2),
#              SABRE_ASAN_BUILD_ONLY=<target> (configure and build that target only, no tests),
#              SABRE_ASAN_GPU=1 (also run the gpu label, on llvmpipe).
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
  -DSABRE_SANITIZE="$sanitize" -DSABRE_WERROR=ON -DSABRE_BUILD_TOOLS=OFF -DSABRE_BUILD_BENCH=OFF >/dev/null
if [ -n "${SABRE_ASAN_BUILD_ONLY:-}" ]; then # scripts/ci_fuzz.sh: just this target, no tests
  cmake --build "$build" --target "$SABRE_ASAN_BUILD_ONLY" --parallel "$jobs"
  exit 0
fi
cmake --build "$build" --parallel "$jobs"

export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:strict_string_checks=1:check_initialization_order=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-report_objects=1}
exclude='gpu|slow'
if [ "${SABRE_ASAN_GPU:-0}" = 1 ]; then exclude='slow'; fi
ctest --test-dir "$build" --output-on-failure -j"$jobs" -LE "$exclude" --timeout 900 "$@"
