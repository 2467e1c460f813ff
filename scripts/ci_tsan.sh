#!/usr/bin/env bash
# CI stage: ThreadSanitizer. Builds only the library, the concurrency, world and batch tests (clang,
# -fsanitize=thread, its own folder, default build-tsan/) and runs them: read-only queries, stats,
# ray casts and CPU renders on one scene from several threads, several scenes built at once, and a
# streamed world's workers building tiles while the main thread updates, renders and edits, and
# batch edits whose sort and walk run on several workers.
# Any data race fails the stage (halt_on_error).
#
# Usage: scripts/ci_tsan.sh [gtest arguments...]   Environment: SABRE_TSAN_BUILD_DIR, SABRE_JOBS.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
"$root/scripts/deps.sh"
build=${SABRE_TSAN_BUILD_DIR:-$root/build-tsan}
jobs=${SABRE_JOBS:-2}
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
  -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g1" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" \
  -DSABRE_SANITIZE=thread -DSABRE_BUILD_TOOLS=OFF -DSABRE_BUILD_BENCH=OFF -DSABRE_INSTALL=OFF -DSABRE_PYTHON=OFF >/dev/null
cmake --build "$build" --target concurrency world batch --parallel "$jobs"
export TSAN_OPTIONS=${TSAN_OPTIONS:-halt_on_error=1:second_deadlock_stack=1:history_size=4}
"$build/tests/concurrency" "$@"
"$build/tests/world" --gtest_filter='World.RandomCameraWalk*:World.AllocationFailures*:World.Edits*:World.Renders*'
"$build/tests/batch" --gtest_filter='Batch.ThreadsEqualOneThread:Batch.LargeBatchWithAttributesOnThreads:Batch.AllocationFailureWithTwoThreads:Batch.TwoThreadsLeaveNoMoreBlocksThanOne:Batch.DeleteThatCompactsOnThreads'
