#!/usr/bin/env bash
# bench_compare.sh: Sabre vs OpenVDB on the workloads W1, W2 and W4 of shared/bench/WORKLOADS.md.
#
# Usage (from anywhere; run it on a quiet machine, nothing else compiling):
#   scripts/bench_compare.sh --rev HEAD --runs 3  # THE comparison for docs/PERFORMANCE.md: the committed
#                                                 #   HEAD, 3 interleaved rounds (the peer's RESULTS.md
#                                                 #   protocol), about 5 min per round on 2 cores
#   scripts/bench_compare.sh                      # one round on the working tree: W1 d 8..12,
#                                                 #   W2 d 8..13, W4 d 10,12, medians of 3 reps
#   scripts/bench_compare.sh --quick              # functional check: d 8..10, W4 d 10, 1 rep
#   scripts/bench_compare.sh --out DIR --reps 5 --install-deps
#   scripts/bench_compare.sh --rev HEAD           # benchmark a committed revision (git archive into a
#                                                 #   temporary folder), not the working tree
#
# What it does:
#   1. builds sabre_bench (Release, into $SABRE_BUILD_DIR, default build-bench/) and the OpenVDB peer
#      vdb_bench from shared/peers/openvdb (Release, outside the repo: $PEER_BUILD_DIR, default
#      /work/peer-build). --install-deps first runs apt-get for the peer's packages (root).
#   2. runs every workload in a fresh process, interleaved: sabre W1, vdb W1, sabre W2, vdb W2,
#      sabre W4, vdb W4 (and again for each round), 1 and 2 threads each.
#   3. writes to the output folder (default out/bench-compare-<UTC time>/):
#        sabre_<W>_r<round>.jsonl, openvdb_<W>_r<round>.jsonl   one file per process
#        sabre.jsonl, openvdb.jsonl                             all of them, concatenated
#        tables.md                                              scripts/bench_tables.py's tables
#        machine.txt, *.stderr                                  machine state, logs
#   Paste tables.md into docs/PERFORMANCE.md.
#
# Environment: SABRE_BUILD_DIR, PEER_SRC (default <repo>/../shared/peers/openvdb), PEER_BUILD_DIR.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"

runs=1
reps=3
out=""
quick=0
install_deps=0
rev=""
w1_d="8:12"
w2_d="8:13"
w4_d="10,12"
while [ $# -gt 0 ]; do
  case "$1" in
    --runs) runs=$2; shift 2 ;;
    --reps) reps=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --quick) quick=1; shift ;;
    --install-deps) install_deps=1; shift ;;
    --rev) rev=$2; shift 2 ;;
    --w1-d) w1_d=$2; shift 2 ;;   # MIN:MAX (the peer takes ranges only)
    --w2-d) w2_d=$2; shift 2 ;;
    --w4-d) w4_d=$2; shift 2 ;;   # list, e.g. 10,12
    -h|--help) sed -n '2,28p' "${BASH_SOURCE[0]}"; exit 0 ;;
    *) echo "bench_compare.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
if [ "$quick" = 1 ]; then
  w1_d="8:10"; w2_d="8:10"; w4_d="10"; reps=1
fi
[ -n "$out" ] || out="out/bench-compare-$(date -u +%Y%m%dT%H%M%SZ)"
mkdir -p "$out"

sabre_src=$root
sabre_build=${SABRE_BUILD_DIR:-build-bench}
if [ -n "$rev" ]; then
  # A clean snapshot of one commit, so that uncommitted work in the tree cannot leak into the run.
  sha=$(git -C "$root" rev-parse --short "$rev^{commit}")
  sabre_src=${TMPDIR:-/tmp}/sabre-bench-src-$sha
  rm -rf "$sabre_src"
  mkdir -p "$sabre_src"
  git -C "$root" archive "$sha" | tar -x -C "$sabre_src"
  sabre_build=$sabre_src/build-bench
fi
peer_src=${PEER_SRC:-$root/../shared/peers/openvdb}
peer_build=${PEER_BUILD_DIR:-/work/peer-build}
jobs=$(nproc 2>/dev/null || echo 2)

# ---- dependencies and builds --------------------------------------------------------------------
if [ "$install_deps" = 1 ]; then
  apt-get update
  apt-get install -y cmake g++ libopenvdb-dev libboost-iostreams-dev libtinygltf-dev nlohmann-json3-dev
fi
if ! ls /usr/lib/*/cmake/OpenVDB/FindOpenVDB.cmake >/dev/null 2>&1; then
  echo "OpenVDB is not installed: apt-get install -y libopenvdb-dev libboost-iostreams-dev" \
       "libtinygltf-dev nlohmann-json3-dev   (or rerun with --install-deps)" >&2
  exit 1
fi
[ -f "$peer_src/vdb_bench.cpp" ] || { echo "peer sources not found in $peer_src (set PEER_SRC)" >&2; exit 1; }

echo "== building sabre_bench from $sabre_src in $sabre_build" >&2
cmake -S "$sabre_src" -B "$sabre_build" -DCMAKE_BUILD_TYPE=Release -DSABRE_BUILD_BENCH=ON \
      -DSABRE_BUILD_TESTS=OFF -DSABRE_BUILD_TOOLS=OFF >/dev/null
cmake --build "$sabre_build" --target sabre_bench --parallel "$jobs" >&2
echo "== building vdb_bench in $peer_build" >&2
cmake -S "$peer_src" -B "$peer_build" -DCMAKE_BUILD_TYPE=Release >/dev/null 2>"$out/peer_cmake.stderr"
cmake --build "$peer_build" --parallel "$jobs" >&2

sabre_bin=$(cd "$sabre_build" && pwd)/sabre_bench
vdb_bin=$(cd "$peer_build" && pwd)/vdb_bench

# ---- machine state ------------------------------------------------------------------------------
{
  echo "date_utc: $(date -u +%Y-%m-%dT%H:%M:%SZ)"
  echo "host: $(uname -a)"
  echo "nproc: $(nproc)"
  grep -m1 'model name' /proc/cpuinfo || true
  echo "loadavg at start: $(cat /proc/loadavg)"
  if [ -n "$rev" ]; then
    echo "sabre source: commit $sha (git archive into $sabre_src)"
  else
    echo "sabre source: working tree at $(git -C "$root" rev-parse --short HEAD 2>/dev/null)$(git -C "$root" diff --quiet 2>/dev/null || echo ' plus uncommitted changes')"
  fi
  echo "protocol: runs=$runs reps=$reps w1_d=$w1_d w2_d=$w2_d w4_d=$w4_d threads=1,2"
} >"$out/machine.txt"
cat "$out/machine.txt" >&2

# ---- the runs: a fresh process per workload, interleaved ----------------------------------------
mkdir -p "$out/images"
failed=""
for r in $(seq 1 "$runs"); do
  for w in W1 W2 W4; do
    case $w in
      W1) sd=$w1_d; vd=(--w1-d "$w1_d") ;;
      W2) sd=$w2_d; vd=(--w2-d "$w2_d") ;;
      W4) sd=$w4_d; vd=(--w4-d "$w4_d") ;;
    esac
    echo "== round $r/$runs: sabre $w (d $sd)  [load $(cut -d' ' -f1-3 /proc/loadavg)]" >&2
    "$sabre_bin" --only "$w" --d "$sd" --reps "$reps" --threads 1,2 \
      >"$out/sabre_${w}_r$r.jsonl" 2>"$out/sabre_${w}_r$r.stderr" \
      || { rc=$?; failed="$failed sabre_${w}_r$r(rc=$rc)"; echo "!! sabre $w failed, rc=$rc" >&2; }
    echo "== round $r/$runs: openvdb $w (d $sd)  [load $(cut -d' ' -f1-3 /proc/loadavg)]" >&2
    (cd "$out/images" && "$vdb_bin" --only "$w" "${vd[@]}" --reps "$reps") \
      >"$out/openvdb_${w}_r$r.jsonl" 2>"$out/openvdb_${w}_r$r.stderr" \
      || { rc=$?; failed="$failed openvdb_${w}_r$r(rc=$rc)"; echo "!! openvdb $w failed, rc=$rc" >&2; }
  done
done
echo "loadavg at end: $(cat /proc/loadavg)" >>"$out/machine.txt"

cat "$out"/sabre_W*_r*.jsonl >"$out/sabre.jsonl"
cat "$out"/openvdb_W*_r*.jsonl >"$out/openvdb.jsonl"
python3 "$root/scripts/bench_tables.py" "$out/sabre.jsonl" "$out/openvdb.jsonl" >"$out/tables.md"
cat "$out/tables.md"
echo "== results in $out (tables.md: paste into docs/PERFORMANCE.md)" >&2
if [ -n "$failed" ]; then
  echo "!! failed processes:$failed (see the .stderr files)" | tee -a "$out/machine.txt" >&2
  exit 1
fi
