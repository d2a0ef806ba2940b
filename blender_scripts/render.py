"""Render a point cloud before / after its fill and coloured by an attribute, headless:

    blender -b [--factory-startup] --python blender_scripts/render.py -- INPUT.ply OUT_PREFIX
        [--attribute detail] [--engine cycles|eevee|workbench] [--size 640x480] [--samples 16]
        [--radius R] [--forward Y --up Z]

Writes OUT_PREFIX_before.png (the points with filled = 0, grey), OUT_PREFIX_after.png (every
point; new ones orange when ``filled`` exists) and OUT_PREFIX_<attribute>.png (coloured by the
attribute with the Mend display palettes: diverging blue-white-red for ``detail`` and signed
attributes, dark blue -> yellow for the others). INPUT is typically the output of
blender_scripts/fill.py or of ``mend fill``.

Points are small spheres of radius ``--radius`` (default 0.6 x the mean point spacing) carrying
the colour attribute of :mod:`mend.display`, so the pictures show what the add-on's display
shows: ``--engine workbench`` is the Solid view coloured by Attribute, ``eevee`` Material
Preview, ``cycles`` (default; CPU, few samples) a final render. The camera looks at the bounding
box from the front-right, above, and frames all of it. ``--forward/--up`` are the file's axes
(as the importer's options). Workbench and EEVEE need an OpenGL context: on Blender 3.4 run
under xvfb-run; the bpy module renders offscreen by itself.

Exit codes: 0 ok, 2 usage, 3 bad input (also: an --attribute the cloud does not have),
4 image not written, 70 unexpected error.
"""

import math
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from headless import (  # noqa: E402  (the scripts' shared boilerplate, beside them)
    INPUT_ERROR, OK, OUTPUT_ERROR, USAGE, Parser, UsageError, add_addon_to_path, main,
)


AXES = ("X", "Y", "Z", "-X", "-Y", "-Z")


def parse(argv):
    parser = Parser(prog="blender -b --python blender_scripts/render.py --")
    parser.add_argument("input")
    parser.add_argument("prefix")
    parser.add_argument("--attribute", default=None, help="point attribute to colour by (default detail if present)")
    parser.add_argument("--engine", choices=("cycles", "eevee", "workbench"), default="cycles")
    parser.add_argument("--forward", default="Y", choices=AXES, help="the file's forward axis")
    parser.add_argument("--up", default="Z", choices=AXES, help="the file's up axis")
    parser.add_argument("--size", default="640x480")
    parser.add_argument("--samples", type=int, default=16)
    parser.add_argument("--radius", type=float, default=0.0)
    args = parser.parse_args(argv)
    try:
        width, height = (int(v) for v in args.size.lower().split("x"))
    except ValueError:
        raise UsageError(f"--size expects WIDTHxHEIGHT, got {args.size!r}") from None
    if width < 16 or height < 16 or args.samples < 1:
        raise UsageError("--size must be at least 16x16 and --samples at least 1")
    args.width, args.height = width, height
    return args


def setup_scene(scene, args):
    from mend import compat

    if args.engine == "cycles":
        scene.render.engine = "CYCLES"
        scene.cycles.device = "CPU"
        scene.cycles.samples = args.samples
        scene.cycles.use_denoising = False
        scene.cycles.max_bounces = 2
    elif args.engine == "eevee":
        scene.render.engine = compat.eevee_engine()
        if hasattr(scene.eevee, "taa_render_samples"):
            scene.eevee.taa_render_samples = args.samples
    else:
        scene.render.engine = "BLENDER_WORKBENCH"
        scene.display.shading.light = "STUDIO"
        scene.display.shading.color_type = "VERTEX"  # Solid view coloured by Attribute
        scene.display.shading.background_type = "WORLD"
    scene.render.resolution_x, scene.render.resolution_y = args.width, args.height
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "PNG"
    scene.render.film_transparent = False
    import bpy

    world = bpy.data.worlds.new("Mend render world")
    compat.use_nodes(world)
    background = world.node_tree.nodes["Background"]
    background.inputs["Color"].default_value = (0.8, 0.82, 0.85, 1.0)
    background.inputs["Strength"].default_value = 0.7
    scene.world = world
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
    sun.data.energy = 3.0
    sun.rotation_euler = (math.radians(40), math.radians(10), math.radians(30))
    scene.collection.objects.link(sun)


def frame_camera(scene, obj):
    """A camera looking at the object's bounding box from the front-right, above."""
    import bpy
    from mathutils import Vector

    corners = [obj.matrix_world @ Vector(corner) for corner in obj.bound_box]
    low = Vector((min(c.x for c in corners), min(c.y for c in corners), min(c.z for c in corners)))
    high = Vector((max(c.x for c in corners), max(c.y for c in corners), max(c.z for c in corners)))
    center, radius = (low + high) / 2, max((high - low).length / 2, 1e-6)
    camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    camera.data.lens = 50
    camera.data.sensor_fit = "AUTO"
    fov = min(camera.data.angle_x, camera.data.angle_x * scene.render.resolution_y / scene.render.resolution_x)
    distance = radius / math.tan(fov / 2) * 1.02
    direction = Vector((1.0, -1.4, 0.9)).normalized()
    camera.location = center + direction * distance
    camera.rotation_euler = (-direction).to_track_quat("-Z", "Y").to_euler()
    camera.data.clip_start = distance / 1000
    camera.data.clip_end = distance * 10
    scene.collection.objects.link(camera)
    scene.camera = camera
    return camera


def show_with(obj, group, radius):
    from mend import compat

    for modifier in list(obj.modifiers):
        obj.modifiers.remove(modifier)
    modifier = obj.modifiers.new("Mend Render", "NODES")
    modifier.node_group = group
    modifier[compat.group_inputs(group)["Radius"].identifier] = radius


GREY = (0.55, 0.55, 0.55, 1.0)


def render(scene, path):
    import bpy

    scene.render.filepath = path
    started = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    if not os.path.isfile(path):
        raise OSError(f"render did not write {path}")
    return time.perf_counter() - started


def run(argv) -> int:
    try:
        args = parse(argv)
    except UsageError as error:
        print(f"mend render.py: {error}", file=sys.stderr)
        return USAGE
    add_addon_to_path()
    import bpy

    import numpy as np

    bpy.ops.wm.read_factory_settings(use_empty=True)
    import mend
    from mend import bridge, display

    if not hasattr(bpy.types, "MEND_OT_import_ply"):
        mend.register()
    if not os.path.isfile(args.input):
        print(f"mend render.py: no such file: {args.input}", file=sys.stderr)
        return INPUT_ERROR
    try:
        bpy.ops.mend.import_ply(filepath=os.path.abspath(args.input), axis_forward=args.forward, axis_up=args.up)
    except RuntimeError as error:
        print(f"mend render.py: cannot read {args.input}: {error}", file=sys.stderr)
        return INPUT_ERROR
    obj = bpy.context.view_layer.objects.active
    count = len(obj.data.vertices)
    attributes = obj.data.attributes
    attribute = args.attribute or display.MODES["DETAIL"]
    if attributes.get(attribute) is None:
        if args.attribute:
            print(f"mend render.py: {args.input} has no point attribute {attribute!r}", file=sys.stderr)
            return INPUT_ERROR
        print(f"mend render.py: no {attribute!r} attribute; no attribute image", file=sys.stderr)
        attribute = None

    scene = bpy.context.scene
    setup_scene(scene, args)
    frame_camera(scene, obj)
    radius = args.radius or 0.6 * (mend.mean_spacing(bridge.get_positions(obj)) or 0.01)
    material = display.build_material("Mend render")
    grey = np.tile(np.array(GREY, np.float32), (count, 1))
    filled = attributes.get(display.MODES["FILLED"])
    # (suffix, colours, keep only the input points)
    images = [("before", grey, True)]
    if filled is not None:
        images.append(("after", display.palette_colors("FILLED", bridge.read_attribute(filled), 0.0, 1.0), False))
    else:
        images.append(("after", grey, False))
    if attribute is not None:
        values = bridge.read_attribute(attributes[attribute]).astype(np.float32).reshape(count, -1)[:, 0]
        if attribute == display.MODES["FILLED"]:
            mode, (low, high) = "FILLED", (0.0, 1.0)
        elif attribute == display.MODES["PROBABILITY"]:
            mode, (low, high) = "PROBABILITY", (0.0, 1.0)
        elif attribute == display.MODES["DETAIL"] or values.min() < 0 < values.max():
            mode, (low, high) = "DETAIL", display.value_range("DETAIL", values)
        else:
            mode, low, high = "PROBABILITY", float(values.min()), float(values.max()) or 1.0
        images.append((attribute, display.palette_colors(mode, values, low, high), False))
    groups = {only: display.build_node_group(f"Mend render {only}", material, only_original=only) for only in (True, False)}

    total = 0.0
    for suffix, colors, only_original in images:
        display.write_colors(obj.data, colors)
        show_with(obj, groups[only_original], radius)
        path = os.path.abspath(f"{args.prefix}_{suffix}.png")
        try:
            seconds = render(scene, path)
        except (OSError, RuntimeError) as error:
            print(f"mend render.py: {error}", file=sys.stderr)
            return OUTPUT_ERROR
        total += seconds
        print(f"mend render.py: {path} ({seconds:.1f} s)")
    print(f"mend render.py: {len(images)} image(s) of {count:,} points, {args.width}x{args.height}, "
          f"{args.engine}, {args.samples} samples, {total:.1f} s")
    return OK


main(run)
