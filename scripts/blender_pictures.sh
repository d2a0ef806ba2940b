#!/usr/bin/env bash
# The README's Blender pictures, headless: the demo bunny with holes (scripts/demo.py), detected
# and filled by the CLI (detail on every point) (build/bin/mend: the add-on imports what the CLI writes), rendered by
# blender_scripts/render.py in Blender 4.5 as a Python module (build/bpy-4.5.18) as Solid view
# (Workbench, colour by Attribute), Material Preview (EEVEE) and Cycles show the add-on's
# display. Writes docs/blender/*.png. Expects scripts/setup.sh to have run.
set -euo pipefail
cd "$(dirname "$0")/.."
out=out/pictures
docs=docs/blender
python=${MEND_PICTURES_PYTHON:-build/bpy-4.5.18/bin/python}
mkdir -p "$out" "$docs"

/usr/bin/python3 scripts/demo.py input "$out" >/dev/null
build/bin/mend detect "$out/bunny_holes.ply" -o "$out/bunny_detected.ply" >/dev/null
# Detail on every point, so the palette covers the whole scan and not only the filled holes.
build/bin/mend fill "$out/bunny_holes.ply" -o "$out/bunny_filled.ply" -q --detail-on-every-point

render() {  # input, prefix, attribute, engine; the bunny is Y-up: Forward -Z, Up Y
  "$python" blender_scripts/render.py -- "$1" "$2" --attribute "$3" --engine "$4" --size 480x360 --samples 16 \
    --forward=-Z --up=Y |
    tail -1
}
render "$out/bunny_filled.ply" "$out/solid" detail workbench
render "$out/bunny_filled.ply" "$out/eevee" detail eevee
render "$out/bunny_filled.ply" "$out/cycles" detail cycles
render "$out/bunny_detected.ply" "$out/detected" boundary_probability workbench

cp "$out/solid_before.png" "$docs/solid_before.png"
cp "$out/solid_after.png" "$docs/solid_filled.png"
cp "$out/solid_detail.png" "$docs/solid_detail.png"
cp "$out/detected_boundary_probability.png" "$docs/solid_boundary_probability.png"
cp "$out/eevee_detail.png" "$docs/material_preview_detail.png"
cp "$out/cycles_detail.png" "$docs/cycles_detail.png"
ls -l "$docs"
