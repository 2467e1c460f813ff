#!/usr/bin/env bash
# W6 and W8 on a machine with an NVIDIA GPU, in one go on a fresh machine: builds sabre_bench
# (Release, only that target) with the compiler and headers found there, then renders W2 d = 12 at
# 1920x1080 with full shading (and depth shading beside it) through a headless EGL context on the
# EGL device platform (no X, no DISPLAY), and prints Mrays/s, the GPU timer used and the GL renderer
# string. The target of issue 4 is >= 1,000 Mrays/s (about 2 ms a frame) with full shading.
# Then W8 (the streamed world, run 1) drawn by the GPU at 1920x1080 with a view distance of 32,768
# voxels, and prints fps at the p99 frame time and the GPU bytes held (issue 22: >= 60 fps at p99,
# <= 2 GB on the GPU). W8 runs only where nvidia-smi finds a GPU (a software renderer would take
# hours): elsewhere the script ends with an error (exit 2) after W6, unless SABRE_W8_ANY=1.
#
#   scripts/gpu_nvidia.sh                 # defaults below
#   SABRE_W6_D=10 SABRE_W6_SIZES=320x180 SABRE_EGL=surfaceless scripts/gpu_nvidia.sh   # a quick try on Mesa
#   SABRE_W6_D=8 SABRE_W6_SIZES=64x36 SABRE_EGL=surfaceless SABRE_W8_ANY=1 SABRE_W8_FRAMES=3 \
#     SABRE_W8_SIZE=64x36 SABRE_W8_VIEW=1024 scripts/gpu_nvidia.sh                    # W8's part on Mesa
#
# Environment (all optional):
#   SABRE_GPU_BUILD   build folder (build-nv)
#   SABRE_W6_D        depths (12)           SABRE_W6_SIZES    sizes (1920x1080)
#   SABRE_W6_SHADING  modes (full,depth)    SABRE_W6_WARMUP / SABRE_W6_FRAMES   (10 / 30)
#   SABRE_EGL         device (default), surfaceless or auto
#   SABRE_DEBS        a folder of .deb files to unpack first (e.g. the GL loaders libegl1 libglvnd0
#                     libopengl0 when the machine lacks them: dpkg -x into /, then ldconfig)
#   SABRE_OUT         where the JSON lines go (gpu_nvidia.jsonl in the build folder)
#   SABRE_W8_FRAMES   W8 frames (1200)      SABRE_W8_SIZE     frame size (1920x1080)
#   SABRE_W8_VIEW     view distance (32768) SABRE_W8_TIMEOUT  seconds before W8 is stopped (3600)
#   SABRE_W8_ANY      1: run W8 without an NVIDIA GPU too
# Needs: cmake >= 3.25, a C++17 compiler, EGL/egl.h and GL/glcorearb.h (libegl-dev, libgl-dev), and
# the headers the library builds with (scripts/deps.sh lists them). A GPU driver with EGL (NVIDIA:
# libEGL_nvidia registered with glvnd) is needed at run time only.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
build=${SABRE_GPU_BUILD:-build-nv}
out=${SABRE_OUT:-$build/gpu_nvidia.jsonl}

if [ -n "${SABRE_DEBS:-}" ]; then
  for f in "$SABRE_DEBS"/*.deb; do dpkg -x "$f" /; done
  ldconfig
fi
# NVIDIA's glvnd vendor file where containers mount the driver (as seen on the lent machines).
for f in /usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json /usr/share/glvnd/egl_vendor.d/10_nvidia.json; do
  if [ -z "${__EGL_VENDOR_LIBRARY_FILENAMES:-}" ] && [ -f "$f" ]; then export __EGL_VENDOR_LIBRARY_FILENAMES=$f; fi
done

echo "== machine"
uname -m; nproc
command -v nvidia-smi > /dev/null && nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader || echo "(no nvidia-smi)"
ldconfig -p | grep -E "libEGL(_nvidia)?\.so|libOpenGL\.so" || echo "(no libEGL / libOpenGL in ldconfig: pass SABRE_DEBS)"

echo "== build ($build)"
jobs=$(nproc)
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -DSABRE_WITH_GL=ON > "$build.cmake.log" 2>&1 || {
  cat "$build.cmake.log"; echo "gpu_nvidia.sh: cmake failed (missing headers? see scripts/deps.sh)"; exit 1; }
cmake --build "$build" -j "$jobs" --target sabre_bench > "$build.build.log" 2>&1 || {
  tail -40 "$build.build.log"; echo "gpu_nvidia.sh: build failed"; exit 1; }

echo "== W6 (EGL ${SABRE_EGL:-device})"
"$build/sabre_bench" --only W6 --w6-d "${SABRE_W6_D:-12}" --w6-sizes "${SABRE_W6_SIZES:-1920x1080}" \
  --w6-shading "${SABRE_W6_SHADING:-full,depth}" --w6-warmup "${SABRE_W6_WARMUP:-10}" \
  --w6-frames "${SABRE_W6_FRAMES:-30}" --w6-egl "${SABRE_EGL:-device}" | tee "$out"

echo "== W8 (EGL ${SABRE_EGL:-device})"
w8=0
if command -v nvidia-smi > /dev/null && nvidia-smi -L > /dev/null 2>&1; then
  w8=1
elif [ "${SABRE_W8_ANY:-0}" = 1 ]; then
  w8=1
  echo "(no NVIDIA GPU: W8 on this machine's renderer, SABRE_W8_ANY=1)"
fi
w8_rc=0
if [ "$w8" = 1 ]; then
  timeout "${SABRE_W8_TIMEOUT:-3600}" "$build/sabre_bench" --only W8 --gpu --w8-runs 1 \
    --w8-frames "${SABRE_W8_FRAMES:-1200}" --w8-size "${SABRE_W8_SIZE:-1920x1080}" \
    --w8-view-distance "${SABRE_W8_VIEW:-32768}" --w6-egl "${SABRE_EGL:-device}" | tee -a "$out" || w8_rc=$?
  if [ "$w8_rc" = 124 ]; then echo "gpu_nvidia.sh: W8 stopped after ${SABRE_W8_TIMEOUT:-3600} s (SABRE_W8_TIMEOUT)"; fi
else
  echo "gpu_nvidia.sh: W8 needs an NVIDIA GPU (nvidia-smi finds none); SABRE_W8_ANY=1 runs it on this renderer"
  w8_rc=2
fi

echo "== summary"
if ! command -v python3 > /dev/null; then
  grep -o '"camera":"[a-z]*"\|"width":[0-9]*\|"shading":"[a-z]*"\|"gpu_ms":[0-9.e+-]*\|"mrays_per_s":[0-9.e+-]*\|"renderer":"[^"]*"\|"frame_ms_p99":[0-9.e+-]*\|"gpu_bytes_max":[0-9]*' "$out"
  exit "$w8_rc"
fi
python3 - "$out" <<'EOF'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.startswith("{")]
for j in rows:
    if j.get("workload") != "W6_gpu_frame":
        continue
    if j.get("skipped"):
        print("skipped:", j.get("reason")); continue
    print("d=%d %dx%d %-5s %-5s %8.3f ms  %9.1f Mrays/s  (beam %.3f ms, raycast %.3f ms; %s)  renderer: %s [%s, %s]" % (
        j["d"], j["width"], j["height"], j["camera"], j["shading"], j["gpu_ms"], j["mrays_per_s"],
        j.get("beam_ms", 0), j.get("raycast_ms", 0), j["gpu_timer"], j["renderer"], j["gl_version"], j["egl_platform"]))
    if "llvmpipe" in j["renderer"] or "softpipe" in j["renderer"]:
        print("   note: a software renderer, not the GPU (driver or EGL vendor file missing?)")
for j in rows:
    if j.get("workload") != "W8" or j.get("note") == "partial":
        continue
    p99 = j["frame_ms_p99"]
    print("W8 %s %dx%d view %g: %d frames, p99 %.2f ms = %.1f fps (target >= 60), p50 %.2f ms; GPU bytes %d "
          "(%.2f GB, target <= 2), pool used %d; update p99 %.3f ms; resident %d of %d; pixels equal the CPU's %.5f" % (
        j["run"], j["width"], j["height"], j["view_distance"], j["frames"], p99, 1000.0 / p99 if p99 > 0 else 0,
        j["frame_ms_p50"], j.get("gpu_bytes_max", 0), j.get("gpu_bytes_max", 0) / 1e9, j.get("pool_used_bytes_max", 0),
        j["update_ms_p99"], j["resident_bytes_max"], j["budget_bytes"], j.get("pixels_equal_cpu", -1)))
EOF
exit "$w8_rc"
