#!/usr/bin/env bash
# bench_ab.sh: one sabre_bench build against another, in one sitting (same machine, same minutes).
#
# Usage:
#   scripts/bench_ab.sh OLD_BENCH NEW_BENCH [--rounds N] [--out DIR] [--reps N] [--no-callgrind]
#   e.g. scripts/bench_ab.sh /work/base-build/sabre_bench build/sabre_bench --rounds 3
#
# What it does:
#   1. W3 under callgrind, for each binary twice: --toggle-collect=SBR_InsertVoxel, then
#      --toggle-collect=SBR_DeleteVoxel (sabre_bench --only W3 --reps 1; about 10 s each, two at a
#      time: instruction counts do not depend on the load).
#   2. N rounds (default 3) of the timed workloads, every one in a fresh process, old and new
#      interleaved per workload; the order flips every other round (old-new, new-old, ...) so that
#      a drift of the machine during the run does not favour one side:
#        W1  --d 10,12 --threads 1,2 --reps R          W2  the same
#        W4  --d 12 --threads 1,2 --reps R             (far and close cameras)
#        W6  --w6-d 10, 1280x720, depth and full shading (full adds the W5 bunny), 5 + 20 frames
#        W7  --reps R                                  (geometry, and colour+normal)
#      R = --reps (default 5). On 2 quiet cores about 40 s a round plus 20 s of callgrind:
#      3 rounds about 2.5 min, 7 about 5 (at load average 6-13, 2 rounds and the callgrind runs
#      took 214 s). More rounds steady the medians: llvmpipe's frames (W6) and the short W1 d = 10
#      and W7 timings are the noisiest rows.
#   3. writes to DIR (default out/bench-ab-<UTC time>/): one .jsonl and .stderr per process,
#      the callgrind outputs (cg_*.out), machine.txt (date, binaries, load before and after) and
#      ab.md, scripts/bench_ab.py's tables (also printed). Exit status 1 when a process failed.
#
# Run it on a quiet machine. Wall-clock figures mean something only against each other, in the
# same run; instruction counts are exact.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)

usage() { awk 'NR > 1 && !/^#/ {exit} NR > 1' "${BASH_SOURCE[0]}"; }
[ $# -ge 1 ] && { [ "$1" = -h ] || [ "$1" = --help ]; } && { usage; exit 0; }
[ $# -ge 2 ] || { usage >&2; exit 2; }
old_bin=$(readlink -f "$1")
new_bin=$(readlink -f "$2")
shift 2
rounds=3
reps=5
out=""
callgrind=1
while [ $# -gt 0 ]; do
  case "$1" in
    --rounds) rounds=$2; shift 2 ;;
    --reps) reps=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --no-callgrind) callgrind=0; shift ;;
    -h|--help) usage; exit 0 ;;
    *) echo "bench_ab.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
for b in "$old_bin" "$new_bin"; do
  [ -x "$b" ] || { echo "bench_ab.sh: $b is not an executable" >&2; exit 2; }
done
# Each binary must load its own library (the build folder's RUNPATH; LD_LIBRARY_PATH would override it).
unset LD_LIBRARY_PATH
lib_of() { ldd "$1" 2>/dev/null | awk '/libsabre/ {print $3}' | xargs -r readlink -f; }
old_lib=$(lib_of "$old_bin")
new_lib=$(lib_of "$new_bin")
if [ -n "$old_lib" ] && [ "$old_lib" = "$new_lib" ]; then
  echo "bench_ab.sh: both binaries load $old_lib: nothing to compare" >&2
  exit 2
fi
src_of() {   # the source tree and commit a build folder was configured from (best effort)
  local c src
  c=$(dirname "$1")/CMakeCache.txt
  [ -f "$c" ] || { echo "?"; return; }
  src=$(sed -n 's/^CMAKE_HOME_DIRECTORY:INTERNAL=//p' "$c")
  echo "$src at $(git -C "$src" log -1 --format=%h 2>/dev/null || echo '?')$(git -C "$src" diff --quiet HEAD 2>/dev/null || echo ' plus uncommitted changes')"
}
mesh=${SABRE_BENCH_MESH:-$root/../shared/data/meshes/bunny.glb}
[ -f "$mesh" ] || { echo "bench_ab.sh: no mesh at $mesh (set SABRE_BENCH_MESH)" >&2; exit 2; }
mesh=$(readlink -f "$mesh")
[ -n "$out" ] || out="$root/out/bench-ab-$(date -u +%Y%m%dT%H%M%SZ)"
mkdir -p "$out"
out=$(cd "$out" && pwd)

args_for() {
  case $1 in
    W1) echo "--only W1 --d 10,12 --threads 1,2 --reps $reps" ;;
    W2) echo "--only W2 --d 10,12 --threads 1,2 --reps $reps" ;;
    W4) echo "--only W4 --d 12 --threads 1,2 --reps $reps" ;;
    W6) echo "--only W6 --w6-d 10 --w6-sizes 1280x720 --w6-shading depth,full --w6-warmup 5 --w6-frames 20 --mesh $mesh" ;;
    W7) echo "--only W7 --reps $reps" ;;
  esac
}

{
  echo "date_utc: $(date -u +%Y-%m-%dT%H:%M:%SZ)"
  echo "old: $old_bin (built $(date -u -r "$old_bin" +%Y-%m-%dT%H:%MZ) from $(src_of "$old_bin"))"
  echo "new: $new_bin (built $(date -u -r "$new_bin" +%Y-%m-%dT%H:%MZ) from $(src_of "$new_bin"))"
  echo "libraries: old ${old_lib:-static}, new ${new_lib:-static}"
  echo "host: $(uname -n), nproc $(nproc), $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')"
  echo "uptime at start: $(uptime)"
  echo "protocol: rounds=$rounds reps=$reps, W1/W2 d 10,12, W4 d 12, W6 d 10 1280x720, W7; order old-new then new-old"
} >"$out/machine.txt"
cat "$out/machine.txt" >&2
start=$(date +%s)
failed=""

run_one() {   # side binary workload round
  local side=$1 bin=$2 w=$3 r=$4 a
  a=$(args_for "$w")
  echo "== $(( $(date +%s) - start )) s: round $r/$rounds, $side $w  [load $(cut -d' ' -f1-3 /proc/loadavg)]" >&2
  # shellcheck disable=SC2086
  (cd "$out" && "$bin" $a) >"$out/${side}_${w}_r$r.jsonl" 2>"$out/${side}_${w}_r$r.stderr" \
    || { failed="$failed ${side}_${w}_r$r(rc=$?)"; echo "!! $side $w failed" >&2; }
}

# ---- 1. instruction counts (exact, so two at a time) ----------------------------------------
if [ "$callgrind" = 1 ]; then
  command -v valgrind >/dev/null || { echo "bench_ab.sh: valgrind not found (apt-get install valgrind, or --no-callgrind)" >&2; exit 2; }
  for op in insert delete; do
    fn=SBR_InsertVoxel; [ $op = delete ] && fn=SBR_DeleteVoxel
    echo "== $(( $(date +%s) - start )) s: callgrind W3, $fn, old and new" >&2
    pids=()
    for side in old new; do
      bin=$old_bin; [ $side = new ] && bin=$new_bin
      (cd "$out" && valgrind --tool=callgrind --toggle-collect=$fn --callgrind-out-file="$out/cg_${side}_$op.out" \
         "$bin" --only W3 --reps 1 >"$out/cg_${side}_$op.jsonl" 2>"$out/cg_${side}_$op.stderr") &
      pids+=($!)
    done
    for i in 0 1; do wait "${pids[$i]}" || failed="$failed callgrind_${op}_$i"; done
  done
fi

# ---- 2. wall times, interleaved -------------------------------------------------------------
for r in $(seq 1 "$rounds"); do
  for w in W1 W2 W4 W6 W7; do
    if [ $((r % 2)) = 1 ]; then
      run_one old "$old_bin" $w "$r"; run_one new "$new_bin" $w "$r"
    else
      run_one new "$new_bin" $w "$r"; run_one old "$old_bin" $w "$r"
    fi
  done
done

echo "uptime at end: $(uptime)" >>"$out/machine.txt"
echo "run time: $(( $(date +%s) - start )) s" >>"$out/machine.txt"
python3 "$root/scripts/bench_ab.py" "$out" >"$out/ab.md"
cat "$out/ab.md"
echo "== results in $out (ab.md: paste into docs/PERFORMANCE.md)" >&2
if [ -n "$failed" ]; then
  echo "!! failed:$failed (see the .stderr files)" | tee -a "$out/machine.txt" >&2
  exit 1
fi
