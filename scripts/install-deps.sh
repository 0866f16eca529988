#!/usr/bin/env bash
# Installs the Debian packages anatomirror builds and tests with; only missing ones.
# Used by `make demo` and `make test`. Nothing is downloaded at build or run time.
set -euo pipefail

# usage: install-deps.sh [fuzz]   (fuzz adds clang and its libFuzzer runtime)
packages=(
  build-essential cmake pkg-config
  libeigen3-dev libcli11-dev nlohmann-json3-dev libnanoflann-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libtinygltf-dev libstb-dev libtinyobjloader-dev
  libegl-dev libopengl-dev libgl1-mesa-dri libegl-mesa0 libglfw3-dev libimgui-dev xvfb xauth
  libopencv-core-dev libopencv-imgproc-dev libopencv-imgcodecs-dev libopencv-videoio-dev
  libavformat-dev libavcodec-dev libavutil-dev
  liblo-dev
)
if [ "${1:-}" = "fuzz" ]; then
  packages+=(clang libclang-rt-14-dev)
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then
    sudo_cmd=(sudo)
  else
    echo "install-deps: need root or sudo to install: ${missing[*]}" >&2
    exit 1
  fi
fi
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq || true
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
