#!/usr/bin/env bash
# W6 on a machine with an NVIDIA GPU, in one go on a fresh machine: builds sabre_bench (Release,
# only that target) with the compiler and headers found there, then renders W2 d = 12 at 1920x1080
# with full shading (and depth shading beside it) through a headless EGL context on the EGL device
# platform (no X, no DISPLAY), and prints Mrays/s, the GPU timer used and the GL renderer string.
# The target of issue 4 is >= 1,000 Mrays/s (about 2 ms a frame) with full shading.
#
#   scripts/gpu_nvidia.sh                 # defaults below
#   SABRE_W6_D=10 SABRE_W6_SIZES=320x180 SABRE_EGL=surfaceless scripts/gpu_nvidia.sh   # a quick try on Mesa
#
# Environment (all optional):
#   SABRE_GPU_BUILD   build folder (build-nv)
#   SABRE_W6_D        depths (12)           SABRE_W6_SIZES    sizes (1920x1080)
#   SABRE_W6_SHADING  modes (full,depth)    SABRE_W6_WARMUP / SABRE_W6_FRAMES   (10 / 30)
#   SABRE_EGL         device (default), surfaceless or auto
#   SABRE_DEBS        a folder of .deb files to unpack first (e.g. the GL loaders libegl1 libglvnd0
#                     libopengl0 when the machine lacks them: dpkg -x into /, then ldconfig)
#   SABRE_OUT         where the JSON lines go (gpu_nvidia.jsonl in the build folder)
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

echo "== summary"
if ! command -v python3 > /dev/null; then
  grep -o '"camera":"[a-z]*"\|"width":[0-9]*\|"shading":"[a-z]*"\|"gpu_ms":[0-9.e+-]*\|"mrays_per_s":[0-9.e+-]*\|"renderer":"[^"]*"' "$out"
  exit 0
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
EOF
