#!/usr/bin/env bash
# The default job: cut holes at fixed places in the glmark2 bunny, detect them, fill them in
# Blender headless (the add-on's own job, as a pipeline runs it), score the fill against the
# removed surface, and render before/after/detail pictures. Results land in out/demo/.
# Expects scripts/setup.sh to have run.
set -euo pipefail
cd "$(dirname "$0")/.."
out=out/demo
mkdir -p "$out"

echo "== 1. input"
/usr/bin/python3 scripts/demo.py input "$out"
build/bin/mend info "$out/bunny_holes.ply"

echo "== 2. detect (build/bin/mend detect)"
build/bin/mend detect "$out/bunny_holes.ply" -o "$out/bunny_detected.ply"

echo "== 3. fill (blender -b --python blender_scripts/fill.py)"
start=$(date +%s.%N)
blender -b --factory-startup --python-exit-code 1 --python blender_scripts/fill.py -- \
  "$out/bunny_holes.ply" "$out/bunny_filled.ply" 2>&1 | grep -v -E "^(Blender 3|Read prefs|$)" || true
test -s "$out/bunny_filled.ply"
echo "fill with Blender start-up: $(echo "$(date +%s.%N) - $start" | bc) s"

echo "== 4. score against the removed surface"
/usr/bin/python3 scripts/demo.py score "$out" "$out/bunny_filled.ply"

echo "== 5. pictures"
blender -b --factory-startup --python-exit-code 1 --python blender_scripts/render.py -- \
  "$out/bunny_filled.ply" "$out/bunny" --attribute detail 2>/dev/null | tail -3 \
  || blender -b --factory-startup --python-exit-code 1 --python blender_scripts/render.py -- \
  "$out/bunny_filled.ply" "$out/bunny" 2>/dev/null | tail -3
ls "$out"/*.png
