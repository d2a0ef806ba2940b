#!/usr/bin/env bash
# Installs every Debian package Mend needs (skipping those present) and builds everything
# into build/: the library, build/bin/mend, the unit tests and addon/mend/_native*.so.
# Idempotent: a second run installs nothing and rebuilds only what changed.
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev libnanoflann-dev libopenvdb-dev libtbb-dev libboost-iostreams-dev
  libgtest-dev pybind11-dev python3-dev python3-numpy python3-pytest python3-scipy
  python3-hypothesis python3-open3d xvfb xauth libgl1-mesa-dri clang libclang-rt-14-dev clang-format
  blender glmark2-data
)
missing=()
for package in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed" || missing+=("$package")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "setup: all ${#PACKAGES[@]} packages present"
fi

cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DPython_EXECUTABLE=/usr/bin/python3 >/dev/null
cmake --build build -j"$(nproc)"
echo "setup: built build/bin/mend and addon/mend/$(basename addon/mend/_native*.so)"
