#!/usr/bin/env bash
# bench_compare.sh: Sabre against its peers on the workloads of shared/bench/WORKLOADS.md, Sabre and
# peer interleaved, every workload in a fresh process. scripts/bench_reference.sh runs it with the
# settings of docs/PERFORMANCE.md.
#
# Usage (from anywhere; run it on a quiet machine, nothing else compiling):
#   scripts/bench_compare.sh                      # W1, W2, W4, one round on the working tree:
#                                                 #   W1 d 8..12, W2 d 8..13, W4 d 10,12, 3 reps
#   scripts/bench_compare.sh --quick              # functional check: d 8..10, W4 d 10, 1 rep, 1 round
#   scripts/bench_compare.sh --workloads W1,W2,W3,W4,W5,W6,W7 --runs 3
#   scripts/bench_compare.sh --rev HEAD           # a committed revision (git archive into a
#                                                 #   temporary folder), not the working tree
#   scripts/bench_compare.sh --sabre-bench build/sabre_bench   # an existing binary, no build
#
# Workloads and peers: W1, W2, W3, W4, W5 against OpenVDB (shared/peers/openvdb, vdb_bench);
# W6 (depth shading) against NanoVDB's GLSL (shared/peers/nanovdb-gl, nvdb_gl_bench, on the same
# OpenGL implementation: llvmpipe without a GPU); W7 Sabre alone (no peer implements it).
#
# Options: --runs N (rounds), --reps N (per process; the peer's W3 takes it as --w3-reps),
#   --peer-w1-reps N (OpenVDB's W1, whose level-set build dominates: default --reps),
#   --no-w1-threads1 (OpenVDB's W1 level-set build at 2 threads only; its tile fill still runs),
#   --w1-d MIN:MAX, --w2-d MIN:MAX (the peer takes ranges only), --w4-d LIST, --w5-d LIST (Sabre;
#   the peer voxelises at 1024 = d 10 only), --w6-d LIST, --w6-sizes WxH,..., --w6-warmup N,
#   --w6-frames N, --out DIR, --install-deps (apt-get the peers' packages; root).
#
# What it does:
#   1. builds sabre_bench (Release, into $SABRE_BUILD_DIR, default build-bench/, through ccache
#      when there is one) unless --sabre-bench names one, and the peers (Release, outside the
#      repository: $PEER_BUILD_DIR, default /work/peer-build; $NVGL_BUILD_DIR, default
#      /work/peer-build-nvgl, only with W6; a W6 peer that does not build is left out, said so).
#   2. per round, per workload: sabre, then the peer, each a fresh process; 1 and 2 threads.
#   3. writes to the output folder (default out/bench-compare-<UTC time>/):
#        sabre_<W>_r<round>.jsonl, openvdb_<W>_r<round>.jsonl, nanovdb-gl_W6_r<round>.jsonl
#        sabre.jsonl, openvdb.jsonl, nanovdb-gl.jsonl   all of them, concatenated
#        tables.md                                       scripts/bench_tables.py's tables
#        machine.txt, *.stderr                           date, commit, load (uptime), logs
#
# Environment: SABRE_BUILD_DIR, PEER_SRC (default <repo>/../shared/peers/openvdb), NVGL_SRC
# (default <repo>/../shared/peers/nanovdb-gl), PEER_BUILD_DIR, NVGL_BUILD_DIR, SABRE_BENCH_MESH
# (default <repo>/../shared/data/meshes/bunny.glb).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"

runs=1
reps=3
peer_w1_reps=""
peer_w1_args=()
out=""
quick=0
install_deps=0
rev=""
sabre_bin=""
workloads="W1,W2,W4"
w1_d="8:12"
w2_d="8:13"
w4_d="10,12"
w5_d="10,11"
w6_d="10,12"
w6_sizes="1280x720,1920x1080"
w6_warmup=10
w6_frames=30
while [ $# -gt 0 ]; do
  case "$1" in
    --runs) runs=$2; shift 2 ;;
    --reps) reps=$2; shift 2 ;;
    --peer-w1-reps) peer_w1_reps=$2; shift 2 ;;
    --no-w1-threads1) peer_w1_args=(--no-w1-threads1); shift ;;
    --out) out=$2; shift 2 ;;
    --quick) quick=1; shift ;;
    --install-deps) install_deps=1; shift ;;
    --rev) rev=$2; shift 2 ;;
    --sabre-bench) sabre_bin=$(readlink -f "$2"); shift 2 ;;
    --workloads) workloads=$2; shift 2 ;;
    --w1-d) w1_d=$2; shift 2 ;;
    --w2-d) w2_d=$2; shift 2 ;;
    --w4-d) w4_d=$2; shift 2 ;;
    --w5-d) w5_d=$2; shift 2 ;;
    --w6-d) w6_d=$2; shift 2 ;;
    --w6-sizes) w6_sizes=$2; shift 2 ;;
    --w6-warmup) w6_warmup=$2; shift 2 ;;
    --w6-frames) w6_frames=$2; shift 2 ;;
    -h|--help) awk 'NR > 1 && !/^#/ {exit} NR > 1' "${BASH_SOURCE[0]}"; exit 0 ;;
    *) echo "bench_compare.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
if [ "$quick" = 1 ]; then
  w1_d="8:10"; w2_d="8:10"; w4_d="10"; w5_d="10"; w6_d="10"; w6_sizes="1280x720"
  w6_warmup=1; w6_frames=3; reps=1; runs=1
fi
[ -n "$peer_w1_reps" ] || peer_w1_reps=$reps
has() { case ",$workloads," in *",$1,"*) return 0 ;; *) return 1 ;; esac; }
[ -n "$out" ] || out="out/bench-compare-$(date -u +%Y%m%dT%H%M%SZ)"
mkdir -p "$out"
out=$(cd "$out" && pwd)
mesh=$(readlink -f "${SABRE_BENCH_MESH:-$root/../shared/data/meshes/bunny.glb}")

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
nvgl_src=${NVGL_SRC:-$root/../shared/peers/nanovdb-gl}
peer_build=${PEER_BUILD_DIR:-/work/peer-build}
nvgl_build=${NVGL_BUILD_DIR:-/work/peer-build-nvgl}
jobs=$(nproc 2>/dev/null || echo 2)

# ---- dependencies and builds --------------------------------------------------------------------
if [ "$install_deps" = 1 ]; then
  apt-get update
  apt-get install -y cmake g++ libopenvdb-dev libboost-iostreams-dev libtinygltf-dev nlohmann-json3-dev \
                     libnanovdb-dev libtbb-dev libegl-dev libgl-dev libegl-mesa0 libgl1-mesa-dri
fi
if ! ls /usr/lib/*/cmake/OpenVDB/FindOpenVDB.cmake >/dev/null 2>&1; then
  echo "OpenVDB is not installed: apt-get install -y libopenvdb-dev libboost-iostreams-dev" \
       "libtinygltf-dev nlohmann-json3-dev   (or rerun with --install-deps)" >&2
  exit 1
fi
[ -f "$peer_src/vdb_bench.cpp" ] || { echo "peer sources not found in $peer_src (set PEER_SRC)" >&2; exit 1; }

if [ -z "$sabre_bin" ]; then
  launcher=()
  command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
  echo "== building sabre_bench from $sabre_src in $sabre_build" >&2
  cmake -S "$sabre_src" -B "$sabre_build" -DCMAKE_BUILD_TYPE=Release -DSABRE_BUILD_BENCH=ON \
        -DSABRE_BUILD_TESTS=OFF -DSABRE_BUILD_TOOLS=OFF "${launcher[@]}" >/dev/null
  cmake --build "$sabre_build" --target sabre_bench --parallel "$jobs" >&2
  sabre_bin=$(cd "$sabre_build" && pwd)/sabre_bench
fi
echo "== building vdb_bench in $peer_build" >&2
cmake -S "$peer_src" -B "$peer_build" -DCMAKE_BUILD_TYPE=Release >/dev/null 2>"$out/peer_cmake.stderr"
cmake --build "$peer_build" --parallel "$jobs" >&2
vdb_bin=$(cd "$peer_build" && pwd)/vdb_bench
nvgl_bin=""
if has W6; then
  echo "== building nvdb_gl_bench in $nvgl_build" >&2
  if cmake -S "$nvgl_src" -B "$nvgl_build" -DCMAKE_BUILD_TYPE=Release >/dev/null 2>"$out/nvgl_cmake.stderr" \
     && cmake --build "$nvgl_build" --parallel "$jobs" >&2 2>>"$out/nvgl_cmake.stderr"; then
    nvgl_bin=$(cd "$nvgl_build" && pwd)/nvdb_gl_bench
  else
    echo "!! the W6 peer did not build (see nvgl_cmake.stderr; packages: libnanovdb-dev libegl-dev" \
         "libgl-dev libegl-mesa0 libgl1-mesa-dri): W6 runs Sabre alone" >&2
  fi
fi

# ---- machine state ------------------------------------------------------------------------------
{
  echo "date_utc: $(date -u +%Y-%m-%dT%H:%M:%SZ)"
  if [ -n "$rev" ]; then
    echo "sabre source: commit $sha (git archive into $sabre_src)"
  else
    echo "sabre source: working tree at $(git -C "$root" rev-parse --short HEAD 2>/dev/null)$(git -C "$root" diff --quiet HEAD 2>/dev/null || echo ' plus uncommitted changes')"
  fi
  echo "sabre_bench: $sabre_bin"
  echo "host: $(uname -a)"
  echo "nproc: $(nproc)"
  grep -m1 'model name' /proc/cpuinfo || true
  echo "uptime at start: $(uptime)"
  echo "protocol: workloads=$workloads runs=$runs reps=$reps peer_w1_reps=$peer_w1_reps ${peer_w1_args[*]} w1_d=$w1_d w2_d=$w2_d" \
       "w4_d=$w4_d w5_d=$w5_d w6_d=$w6_d w6_sizes=$w6_sizes w6_frames=$w6_warmup+$w6_frames threads=1,2"
} >"$out/machine.txt"
cat "$out/machine.txt" >&2

# ---- the runs: a fresh process per workload, interleaved ----------------------------------------
mkdir -p "$out/images"
failed=""
start=$(date +%s)
run() {   # label file command...: one process, its JSON lines into file
  local label=$1 file=$2
  shift 2
  echo "== $(( $(date +%s) - start )) s: $label  [load $(cut -d' ' -f1-3 /proc/loadavg)]" >&2
  (cd "$out/images" && "$@") >"$out/$file.jsonl" 2>"$out/$file.stderr" \
    || { local rc=$?; failed="$failed $file(rc=$rc)"; echo "!! $file failed, rc=$rc" >&2; }
}
for r in $(seq 1 "$runs"); do
  for w in ${workloads//,/ }; do
    tag="round $r/$runs: $w"
    case $w in
      W1) run "$tag sabre" "sabre_W1_r$r" "$sabre_bin" --only W1 --d "$w1_d" --reps "$reps" --threads 1,2
          run "$tag openvdb" "openvdb_W1_r$r" "$vdb_bin" --only W1 --w1-d "$w1_d" --reps "$peer_w1_reps" "${peer_w1_args[@]}" ;;
      W2) run "$tag sabre" "sabre_W2_r$r" "$sabre_bin" --only W2 --d "$w2_d" --reps "$reps" --threads 1,2
          run "$tag openvdb" "openvdb_W2_r$r" "$vdb_bin" --only W2 --w2-d "$w2_d" --reps "$reps" ;;
      W3) run "$tag sabre" "sabre_W3_r$r" "$sabre_bin" --only W3 --reps "$reps"
          run "$tag openvdb" "openvdb_W3_r$r" "$vdb_bin" --only W3 --w3-reps "$reps" ;;
      W4) run "$tag sabre" "sabre_W4_r$r" "$sabre_bin" --only W4 --d "$w4_d" --reps "$reps" --threads 1,2
          run "$tag openvdb" "openvdb_W4_r$r" "$vdb_bin" --only W4 --w4-d "$w4_d" --reps "$reps" ;;
      W5) run "$tag sabre" "sabre_W5_r$r" "$sabre_bin" --only W5 --d "$w5_d" --reps "$reps" --threads 1,2 --mesh "$mesh"
          run "$tag openvdb" "openvdb_W5_r$r" "$vdb_bin" --only W5 --mesh "$mesh" --mesh-res 1024 --reps "$reps" ;;
      W6) run "$tag sabre" "sabre_W6_r$r" "$sabre_bin" --only W6 --w6-d "$w6_d" --w6-shading depth \
            --w6-sizes "$w6_sizes" --w6-warmup "$w6_warmup" --w6-frames "$w6_frames"
          if [ -n "$nvgl_bin" ]; then
            run "$tag nanovdb-gl" "nanovdb-gl_W6_r$r" "$nvgl_bin" --d "$w6_d" --sizes "$w6_sizes" --split-ssbo \
              --warmup "$w6_warmup" --frames "$w6_frames" --no-images
          fi ;;
      W7) run "$tag sabre" "sabre_W7_r$r" "$sabre_bin" --only W7 --reps "$reps" ;;
      *) echo "bench_compare.sh: no workload $w (W1..W7)" >&2; exit 2 ;;
    esac
  done
done
echo "uptime at end: $(uptime)" >>"$out/machine.txt"
echo "run time: $(( $(date +%s) - start )) s" >>"$out/machine.txt"

cat "$out"/sabre_W*_r*.jsonl >"$out/sabre.jsonl"
cat "$out"/openvdb_W*_r*.jsonl >"$out/openvdb.jsonl" 2>/dev/null || : >"$out/openvdb.jsonl"
cat "$out"/nanovdb-gl_W*_r*.jsonl >"$out/nanovdb-gl.jsonl" 2>/dev/null || : >"$out/nanovdb-gl.jsonl"
python3 "$root/scripts/bench_tables.py" "$out/sabre.jsonl" "$out/openvdb.jsonl" "$out/nanovdb-gl.jsonl" \
  --machine "$out/machine.txt" >"$out/tables.md"
cat "$out/tables.md"
echo "== results in $out (tables.md: paste into docs/PERFORMANCE.md)" >&2
if [ -n "$failed" ]; then
  echo "!! failed processes:$failed (see the .stderr files)" | tee -a "$out/machine.txt" >&2
  exit 1
fi
