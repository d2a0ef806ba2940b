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

# --- Blender 4.x / 5.x as Python modules (bpy from PyPI) for the add-on suite (scripts/test.sh):
# one virtual environment per pinned version, build/bpy-<version>, made with Debian's
# /usr/bin/python3 (3.11, the Python these bpy wheels are built for), with pytest. PyPI keeps
# only the current LTS window of bpy; MEND_BPY_VERSIONS overrides the list ("" skips them).
BPY_VERSIONS=${MEND_BPY_VERSIONS-4.2.23 4.5.18 5.0.1}
BPY_PYTEST=pytest==9.2.0
for version in $BPY_VERSIONS; do
  venv=build/bpy-$version
  stamp="$venv/.mend-installed"
  if [ "$(cat "$stamp" 2>/dev/null)" = "bpy==$version $BPY_PYTEST" ]; then
    continue
  fi
  echo "setup: installing bpy $version into $venv (about 1 GB)"
  [ -x "$venv/bin/python" ] || /usr/bin/python3 -m venv "$venv"
  "$venv/bin/python" -m pip install -q --disable-pip-version-check "bpy==$version" "$BPY_PYTEST"
  echo "bpy==$version $BPY_PYTEST" >"$stamp"
done
[ -z "$BPY_VERSIONS" ] || echo "setup: bpy ${BPY_VERSIONS// /, } in build/bpy-<version>"
