#!/usr/bin/env bash
# bench_reference.sh: the figures of docs/PERFORMANCE.md, Sabre beside its peers, in one sitting.
#
# Usage:
#   scripts/bench_reference.sh                            # builds sabre_bench (build-bench/) and the
#                                                         #   peers, 3 rounds: about 2.5-3 min a round
#                                                         #   on 2 quiet cores (7-8 at load average 12)
#   scripts/bench_reference.sh --sabre-bench build/sabre_bench   # an existing Release binary
#   scripts/bench_reference.sh --quick                    # functional check, shortest settings (< 1 min)
#   scripts/bench_reference.sh --runs 1 --out DIR ...     # any other bench_compare.sh option
#
# Every workload of shared/bench/WORKLOADS.md that Sabre and a peer both implement: W1, W2, W3,
# W4, W5 against OpenVDB (shared/peers/openvdb), W6 (depth shading, d = 10 and 12, 1280x720,
# 2 warm-up + 7 timed frames) against NanoVDB's GLSL on the same OpenGL implementation
# (shared/peers/nanovdb-gl; llvmpipe here), and W7, which only Sabre runs. Sabre and peer alternate
# per workload, every workload in a fresh process, 3 reps a process (OpenVDB's W1: 1 rep, and its
# level-set build at 2 threads only: at d = 12 it takes about 11 s, 19 s on 1 thread), the median
# of the rounds in each cell.
# It runs scripts/bench_compare.sh with these settings; the output folder (default
# out/bench-reference-<UTC time>/) holds tables.md (one table per workload, with the date, commit
# and load on top: paste it into docs/PERFORMANCE.md), machine.txt and every process's JSONL.
# Peer packages (Debian 12): libopenvdb-dev libboost-iostreams-dev libtinygltf-dev
# nlohmann-json3-dev libnanovdb-dev libtbb-dev libegl-dev libgl-dev libegl-mesa0 libgl1-mesa-dri
# (or pass --install-deps).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
case "${1:-}" in -h|--help) awk 'NR > 1 && !/^#/ {exit} NR > 1' "${BASH_SOURCE[0]}"; exit 0 ;; esac

has_out=0
for a in "$@"; do [ "$a" = --out ] && has_out=1; done
out_arg=()
[ "$has_out" = 1 ] || out_arg=(--out "$root/out/bench-reference-$(date -u +%Y%m%dT%H%M%SZ)")

exec "$root/scripts/bench_compare.sh" --workloads W1,W2,W3,W4,W5,W6,W7 --runs 3 --reps 3 --peer-w1-reps 1 --no-w1-threads1 \
  --w1-d 8:12 --w2-d 8:13 --w4-d 10,12 --w5-d 10,11 --w6-d 10,12 --w6-sizes 1280x720 \
  --w6-warmup 2 --w6-frames 7 "${out_arg[@]}" "$@"
