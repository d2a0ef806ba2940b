#!/usr/bin/env bash
# Builds the Blender extension package dist/mend-<version>.zip (Blender 4.2 and later, Linux
# x86_64, Python 3.11):
#   blender_manifest.toml   id "mend", the version of CMakeLists.txt, Blender 4.2 minimum,
#                           licence, the "files" permission, the wheel
#   mend/... add-on code    addon/mend/*.py and addon/mend/api/*.py (no compiled module)
#   wheels/mend_native-*.whl  the native module built by scikit-build-core (pip wheel, from the
#                           top CMakeLists.txt into build/, so it shares setup.sh's objects) and
#                           repaired by auditwheel: Debian's OpenVDB, TBB, boost, Imath,
#                           log4cplus ... are copied into the wheel under hashed names.
# Tools come from build/package-venv (Debian's /usr/bin/python3, pinned scikit-build-core,
# auditwheel, patchelf). Needs the Debian packages of scripts/setup.sh.
set -euo pipefail
cd "$(dirname "$0")/.."

VERSION=$(sed -n 's/^project(mend VERSION \([0-9.]*\).*/\1/p' CMakeLists.txt)
TOOLS=build/package-venv
PINS=(scikit-build-core==1.2.1 auditwheel==6.8.2 patchelf==0.19.3.0)
if [ "$(cat "$TOOLS/.mend-installed" 2>/dev/null)" != "${PINS[*]}" ]; then
  [ -x "$TOOLS/bin/python" ] || /usr/bin/python3 -m venv "$TOOLS"
  "$TOOLS/bin/python" -m pip install -q --disable-pip-version-check "${PINS[@]}"
  echo "${PINS[*]}" >"$TOOLS/.mend-installed"
fi

rm -rf build/wheel-raw build/wheel build/extension
echo "package: building the mend-native wheel (scikit-build-core)"
PATH="$PWD/$TOOLS/bin:$PATH" "$TOOLS/bin/python" -m pip wheel . -q --no-build-isolation --no-deps \
  --disable-pip-version-check -w build/wheel-raw \
  --config-settings=build-dir=build --config-settings=cmake.define.Python_EXECUTABLE=/usr/bin/python3
echo "package: bundling shared libraries (auditwheel repair)"
PATH="$PWD/$TOOLS/bin:$PATH" "$TOOLS/bin/auditwheel" repair -w build/wheel build/wheel-raw/mend_native-*.whl
wheel=$(ls build/wheel/mend_native-*.whl)

mkdir -p build/extension/wheels build/extension/api dist
cp addon/mend/*.py build/extension/
cp addon/mend/api/*.py build/extension/api/
cp "$wheel" build/extension/wheels/
cat >build/extension/blender_manifest.toml <<MANIFEST
schema_version = "1.0.0"

id = "mend"
version = "$VERSION"
name = "Mend"
tagline = "Fill holes in point-cloud scans with detail copied from the scan"
maintainer = "Mend"
type = "add-on"
tags = ["Import-Export", "Mesh"]

blender_version_min = "4.2.0"
license = ["SPDX:GPL-3.0-or-later"]
platforms = ["linux-x64"]
wheels = ["./wheels/$(basename "$wheel")"]

[permissions]
files = "Import and export PLY point clouds"
MANIFEST

zip="dist/mend-$VERSION.zip"
rm -f "$zip"
/usr/bin/python3 - "$zip" build/extension <<'PY'
import os, sys, zipfile
target, root = sys.argv[1], sys.argv[2]
with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as archive:
    for folder, _, files in sorted(os.walk(root)):
        for name in sorted(files):
            path = os.path.join(folder, name)
            archive.write(path, os.path.relpath(path, root))
PY
echo "package: $zip ($(du -k "$zip" | cut -f1) KiB; wheel $(du -k "$wheel" | cut -f1) KiB: $(basename "$wheel"))"
