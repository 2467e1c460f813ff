#!/usr/bin/env bash
# Installs the Debian 12 packages Sabre needs to build and test, only those missing.
# Non-interactive; run as root (or with sudo).
set -euo pipefail

packages=(
  cmake        # >= 3.25
  make
  g++
  gcc          # the C99 header test and the C consumer
  pkg-config
  libgtest-dev # GoogleTest (tests)
  libstb-dev   # stb_image_write.h (PNG writer)
  libcli11-dev # CLI11 (the sabre command line)
  libxxhash-dev # xxhash.h (scene file checksums; header only)
  libtinygltf-dev    # tiny_gltf.h (mesh import; compiled inside the project)
  nlohmann-json3-dev # nlohmann/json.hpp (tinygltf's JSON parser)
  libegl-dev   # EGL/egl.h (GPU renderer; libEGL itself is loaded at run time)
  libgl-dev    # GL/glcorearb.h (GPU renderer)
  libegl-mesa0 libgl1-mesa-dri # Mesa's EGL and llvmpipe: the GPU tests run headless on the CPU
  glslang-tools # glslangValidator (the shader check test)
  libglfw3-dev  # GLFW 3.3: the viewer's window and input (apps/viewer)
  libimgui-dev  # Dear ImGui 1.86 with its glfw and opengl3 backends (libimgui.a): the viewer's overlay
  xvfb xauth    # a virtual X server: the viewer's tests open a real window without a display
  libglx-mesa0  # Mesa's GLX (llvmpipe in the viewer's window)
  # The Python binding (python/, for /usr/bin/python3) and its tests
  python3-dev pybind11-dev python3-numpy # the extension's build
  python3-pytest                         # its tests (ctest label python)
  python3-setuptools python3-pip python3-wheel # pip install --no-build-isolation . (setup.py)
)

missing=()
for p in "${packages[@]}"; do
  # dpkg-query prints "install ok installed" for an installed package.
  if [ "$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null)" != "install ok installed" ]; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "deps: all packages present"
  exit 0
fi

echo "deps: installing ${missing[*]}"
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then
    SUDO=sudo
  else
    echo "deps: missing packages (${missing[*]}) and not root; run as root" >&2
    exit 1
  fi
else
  SUDO=
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
