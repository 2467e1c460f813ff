#!/usr/bin/env bash
# CI stage: libFuzzer. Builds every fuzz target present (fuzz/fuzz_*.cpp) with clang,
# -fsanitize=fuzzer,address,undefined, linked against the sanitizer stage's libsabre.a (which is
# compiled with -fsanitize=fuzzer-no-link for this: the library is not compiled again), and runs
# each for SABRE_FUZZ_SECONDS (default 30) from a seed corpus made at run time in a temporary
# folder: the shared meshes (../shared/data/meshes, files under 1 MiB) for fuzz_import, saved
# scenes written by fuzz/make_corpus.cpp for fuzz_load (.svo) and fuzz_vox (the same exported as
# .vox), fuzz/corpus/<target>/, and for every
# target the saved regressions fuzz/regressions/<target>/.
# Any crash, leak, timeout or out-of-memory fails the stage, and its input is copied to
# fuzz/regressions/<target>/ (commit it with the fix: the fuzz_replay_<target> ctest replays it).
#
# Usage: scripts/ci_fuzz.sh [seconds] [target...]   e.g. scripts/ci_fuzz.sh 300 fuzz_voxels
# Environment: SABRE_ASAN_BUILD_DIR (the sanitizer build, default build-asan/; configured and
#              its libsabre.a built here if missing), SABRE_FUZZ_SECONDS, SABRE_JOBS,
#              SABRE_MESH_DIR (default ../shared/data/meshes).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
secs=${1:-${SABRE_FUZZ_SECONDS:-30}}
shift || true
build=${SABRE_ASAN_BUILD_DIR:-$root/build-asan}
meshes=${SABRE_MESH_DIR:-$root/../shared/data/meshes}
jobs=${SABRE_JOBS:-2}

# The library: the sanitizer stage's build (configure and build only libsabre.a when run alone).
SABRE_ASAN_BUILD_ONLY=sabre_static "$root/scripts/ci_sanitize.sh"
lib=$build/libsabre.a
epb=$(sed -n 's/^SABRE_ENTRIES_PER_BLOCK:STRING=//p' "$build/CMakeCache.txt")

targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  for f in "$root"/fuzz/fuzz_*.cpp; do [ -e "$f" ] && targets+=("$(basename "$f" .cpp)"); done
fi
[ ${#targets[@]} -gt 0 ] || { echo "ci_fuzz: no fuzz targets under fuzz/" >&2; exit 1; }

bin=$build/fuzz-bin
mkdir -p "$bin"
flags=(-std=c++17 -O1 -g1 -fno-omit-frame-pointer -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all
       -DSBR_STATIC -DSVO_ENTRIES_PER_BLOCK="$epb" -I"$root/include" -I"$root/src")
pids=()
for t in "${targets[@]}"; do
  echo "== ci_fuzz: building $t"
  clang++ "${flags[@]}" "$root/fuzz/$t.cpp" "$lib" -lpthread -o "$bin/$t" &
  pids+=($!)
  if [ ${#pids[@]} -ge "$jobs" ]; then wait "${pids[0]}"; pids=("${pids[@]:1}"); fi
done
if [ -f "$root/fuzz/make_corpus.cpp" ]; then # a plain program (no libFuzzer main)
  clang++ "${flags[@]/-fsanitize=fuzzer,address,undefined/-fsanitize=fuzzer-no-link,address,undefined}" \
    "$root/fuzz/make_corpus.cpp" "$lib" -lpthread -o "$bin/make_corpus" &
  pids+=($!)
fi
for p in "${pids[@]}"; do wait "$p"; done

tmp=$(mktemp -d "${TMPDIR:-/tmp}/sabre-fuzz.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
summary=$build/fuzz-summary.txt
: >"$summary"
failed=()
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
for t in "${targets[@]}"; do
  corpus=$tmp/$t/corpus
  art=$tmp/$t/artifacts
  mkdir -p "$corpus" "$art"
  case $t in
    fuzz_import)
      if [ -d "$meshes" ]; then
        find "$meshes" \( -name '*.glb' -o -name '*.gltf' \) -size -1024k -exec cp {} "$corpus/" \;
      fi ;;
    fuzz_load|fuzz_vox) # small saved scenes (.svo) or the same exported as .vox, by fuzz/make_corpus.cpp
      kind=svo; [ "$t" = fuzz_vox ] && kind=vox
      if [ -x "$bin/make_corpus" ]; then ASAN_OPTIONS=detect_leaks=0 "$bin/make_corpus" "$corpus" "$kind" >/dev/null; fi ;;
  esac
  for d in "$root/fuzz/corpus/$t" "$root/fuzz/regressions/$t"; do
    if [ -d "$d" ]; then find "$d" -maxdepth 1 -type f ! -name '.*' -exec cp {} "$corpus/" \; ; fi
  done
  seeds=$(find "$corpus" -type f | wc -l)
  echo "== ci_fuzz: $t for $secs s from $seeds seeds"
  rc=0
  "$bin/$t" -max_total_time="$secs" -rss_limit_mb=2048 -timeout=20 -max_len=1048576 -print_final_stats=1 \
    -artifact_prefix="$art/" "$corpus" >"$tmp/$t/log" 2>&1 || rc=$?
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$tmp/$t/log" | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$tmp/$t/log" | tail -1 | cut -d' ' -f2)
  echo "$t: rc=$rc executions=${execs:-?} coverage=${cov:-?} seconds=$secs seeds=$seeds" | tee -a "$summary"
  if [ "$rc" != 0 ] || [ -n "$(ls -A "$art")" ]; then
    tail -60 "$tmp/$t/log"
    mkdir -p "$root/fuzz/regressions/$t"
    for a in "$art"/*; do [ -e "$a" ] && cp "$a" "$root/fuzz/regressions/$t/" && echo "kept $root/fuzz/regressions/$t/$(basename "$a")"; done
    failed+=("$t")
  fi
done
if [ ${#failed[@]} -gt 0 ]; then
  echo "ci_fuzz: FAILED: ${failed[*]} (inputs kept under fuzz/regressions/)" >&2
  exit 1
fi
echo "ci_fuzz: all targets clean"
