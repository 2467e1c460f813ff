#!/usr/bin/env bash
# Builds Sabre and runs the main job. With a display ($DISPLAY or $WAYLAND_DISPLAY) and no
# arguments it opens the viewer (build/sabre_viewer: the bundled bunny, editable); where the viewer
# cannot open a window (no display that works, no OpenGL 4.5) or SABRE_HEADLESS=1 is set, and
# whenever arguments are given, it renders the bundled default scene (procedural terrain, depth 9)
# headlessly into out/default.png, printing the GPU time. Extra arguments go to `sabre render`,
# e.g. --scene sphere.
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
