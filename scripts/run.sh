#!/usr/bin/env bash
# Builds Sabre and runs the main job. With a display ($DISPLAY or $WAYLAND_DISPLAY) and no
# arguments it opens the viewer (build/sabre_viewer: the bundled bunny, editable); where the viewer
# cannot open a window (no display that works, no OpenGL 4.5) or SABRE_HEADLESS=1 is set, and
# whenever arguments are given, it renders the bundled default scene (procedural terrain, depth 9)
# headlessly into out/default.png, printing the GPU time, and a frame of the unbounded streamed
# world (the w8_terrain generator, its tiles around the camera baked into the store out/world_store
# first) into out/world.png on the CPU. Extra arguments go to `sabre render`, e.g. --scene sphere.
# With a display, `build/sabre_viewer --world` flies over that world instead of the bunny.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"

"$root/scripts/build.sh"
build_dir=${SABRE_BUILD_DIR:-build}
if [ $# -eq 0 ] && [ -z "${SABRE_HEADLESS:-}" ] && [ -n "${DISPLAY:-}${WAYLAND_DISPLAY:-}" ] \
   && [ -x "$build_dir/sabre_viewer" ]; then
  status=0
  "$build_dir/sabre_viewer" || status=$?
  # 3: no display that works or no OpenGL 4.5 context (the viewer said why); render headlessly.
  if [ "$status" -ne 3 ]; then exit "$status"; fi
  echo "run: the viewer could not open a window; rendering headlessly instead"
fi
mkdir -p out
"$build_dir/sabre" render out/default.png "$@"
echo "image: $root/out/default.png"
"$build_dir/sabre" world bake out/world_store --generator w8_terrain --region 0,0,1024,1024
"$build_dir/sabre" world render out/world_store out/world.png --camera 0,200,0.5,100,165,20.5 --size 1280x720 \
  --view-distance 1024
echo "world: $root/out/world.png"
