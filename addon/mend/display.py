"""One-click display of Mend's results: points coloured by an attribute, and back to normal.

:func:`show` colours a mesh object's points in every viewport mode:

* the palette colour of each point is computed here (numpy) and stored as the FLOAT_COLOR point
  attribute :data:`COLOR_ATTRIBUTE`, made the mesh's active colour;
* the geometry-nodes modifier ``"Mend Display"`` (its own node group) puts a small icosphere
  (radius: a modifier input, about half the point spacing) on every point, realizes them into
  one mesh that carries the colour, joins the input vertices back (so the result keeps the
  input mesh's active colour) and sets a material;
* the material reads the colour attribute (Attribute node -> Principled BSDF base colour and
  emission, so the colours read under any light): Material Preview (EEVEE) and Cycles;
* the 3D views' Solid shading and the scene's Workbench render colour by Attribute.

Loose vertices are not drawn in Object Mode, and Blender 3.4 to 4.5 draw point clouds in Solid
view in one flat colour whatever the attribute: hence instanced spheres, not Mesh to Points.

Palettes: detail texture, diverging blue-white-red, symmetric about 0 (like Fig. 1i of the
paper); boundary probability, dark blue -> teal -> yellow over [0, 1]; filled, grey for input
points and orange for new ones.

:func:`clear` removes the modifier, the colour attribute, and the node group and material it
made when nothing else uses them, and puts the shading and active colour back. Mend's
datablocks carry the custom property ``"mend_display"`` so that only Mend's own are removed.
"""

from __future__ import annotations

import bpy
import numpy as np

from . import api, bridge, compat
from .api import names

MODIFIER = "Mend Display"
TAG = "mend_display"
COLOR_ATTRIBUTE = bridge.DISPLAY_ONLY_ATTRIBUTE
_PREVIOUS_COLOR = "mend_display_previous_color"  # mesh property: the active colour before show()
_PREVIOUS_SHADING = "mend_display_previous_shading"  # scene property: Solid view colour type

MODES = {
    "DETAIL": names.DETAIL,
    "PROBABILITY": names.BOUNDARY_PROBABILITY,
    "FILLED": names.FILLED,
}
MODES_UI = (
    ("DETAIL", "Detail", "Detail texture, diverging blue-white-red"),
    ("PROBABILITY", "Boundary Probability", "Boundary probability from 0 to 1"),
    ("FILLED", "Filled", "New points against the original ones"),
)

# (position, RGBA) stops of each palette, linear colour.
PALETTES = {
    "DETAIL": ((0.0, (0.02, 0.10, 0.55, 1.0)), (0.5, (0.95, 0.95, 0.95, 1.0)), (1.0, (0.60, 0.02, 0.02, 1.0))),
    "PROBABILITY": ((0.0, (0.03, 0.02, 0.25, 1.0)), (0.5, (0.05, 0.45, 0.45, 1.0)), (1.0, (1.0, 0.85, 0.05, 1.0))),
    "FILLED": ((0.0, (0.45, 0.45, 0.45, 1.0)), (0.5, (1.0, 0.35, 0.02, 1.0))),
}
_STEPPED = {"FILLED"}  # palettes with constant steps, not linear blends


def is_shown(obj) -> bool:
    return obj is not None and obj.type == "MESH" and obj.modifiers.get(MODIFIER) is not None


def value_range(mode: str, values: np.ndarray) -> tuple[float, float]:
    """The attribute values mapped to the ends of the palette: for detail, ±(90th percentile of
    |detail|), so that the relief reads; larger values take the end colours."""
    if mode == "DETAIL":
        finite = np.abs(values[np.isfinite(values)])
        extent = float(np.percentile(finite, 90)) if finite.size else 0.0
        extent = extent if extent > 0 else (float(finite.max()) if finite.size and finite.max() > 0 else 1.0)
        return -extent, extent
    return 0.0, 1.0


def palette_colors(mode: str, values, low: float, high: float) -> np.ndarray:
    """Linear RGBA float32 (N, 4) of ``values`` mapped from [low, high] onto the mode's palette
    (clamped; non-finite values take the low end)."""
    values = np.asarray(values, dtype=np.float64).reshape(-1)
    span = high - low if high > low else 1.0
    t = np.clip(np.nan_to_num((values - low) / span, nan=0.0, posinf=1.0, neginf=0.0), 0.0, 1.0)
    positions = np.array([stop[0] for stop in PALETTES[mode]])
    colors = np.array([stop[1] for stop in PALETTES[mode]])
    if mode in _STEPPED:
        index = np.searchsorted(positions, t, side="right") - 1
        return colors[np.clip(index, 0, len(colors) - 1)].astype(np.float32)
    return np.stack([np.interp(t, positions, colors[:, c]) for c in range(4)], axis=1).astype(np.float32)


def _spacing(obj) -> float:
    spacing = float(getattr(obj.mend, "spacing", 0.0) or 0.0)
    if spacing <= 0 and len(obj.data.vertices) > 1:
        spacing = api.mean_spacing(bridge.get_positions(obj))
    return spacing if spacing > 0 else 0.01


def point_radius(obj) -> float:
    radius = float(obj.mend.point_radius)
    return radius if radius > 0 else 0.5 * _spacing(obj)


def build_node_group(name: str, material, only_original: bool = False) -> bpy.types.NodeTree:
    """Group Input -> Instance on Points (icosphere of the input "Radius") -> Realize Instances
    -> Set Material -> Join Geometry (with the input vertices) -> Group Output.

    ``only_original`` keeps the points whose ``filled`` is 0 (all when it is missing): the
    cloud before the fill, for renders."""
    group = bpy.data.node_groups.new(name, "GeometryNodeTree")
    group[TAG] = True
    compat.new_group_socket(group, "INPUT", "NodeSocketGeometry", "Geometry")
    radius = compat.new_group_socket(group, "INPUT", "NodeSocketFloat", "Radius", subtype="DISTANCE")
    radius.default_value, radius.min_value = 0.01, 0.0
    compat.new_group_socket(group, "OUTPUT", "NodeSocketGeometry", "Geometry")
    nodes, links = group.nodes, group.links
    source = nodes.new("NodeGroupInput")
    sphere = nodes.new("GeometryNodeMeshIcoSphere")
    sphere.inputs["Subdivisions"].default_value = 1
    instance = nodes.new("GeometryNodeInstanceOnPoints")
    realize = nodes.new("GeometryNodeRealizeInstances")
    set_material = nodes.new("GeometryNodeSetMaterial")
    set_material.inputs["Material"].default_value = material
    join = nodes.new("GeometryNodeJoinGeometry")
    sink = nodes.new("NodeGroupOutput")
    for x, node in enumerate((source, instance, realize, set_material, join, sink)):
        node.location = (220 * x, 0)
    sphere.location = (0, -250)
    links.new(source.outputs["Geometry"], instance.inputs["Points"])
    links.new(source.outputs["Radius"], sphere.inputs["Radius"])
    links.new(sphere.outputs["Mesh"], instance.inputs["Instance"])
    links.new(instance.outputs["Instances"], realize.inputs["Geometry"])
    links.new(realize.outputs["Geometry"], set_material.inputs["Geometry"])
    # The spheres first, then the input vertices (loose, not drawn): the joined mesh then keeps
    # the input's active colour, which Solid view's Attribute colouring shows.
    links.new(set_material.outputs["Geometry"], join.inputs["Geometry"])
    links.new(source.outputs["Geometry"], join.inputs["Geometry"])
    links.new(join.outputs["Geometry"], sink.inputs["Geometry"])
    if only_original:
        filled = nodes.new("GeometryNodeInputNamedAttribute")
        filled.data_type = "FLOAT"
        filled.inputs["Name"].default_value = names.FILLED
        keep = nodes.new("ShaderNodeMath")
        keep.operation = "LESS_THAN"
        keep.inputs[1].default_value = 0.5
        filled.location, keep.location = (0, -450), (220, -450)
        links.new(compat.enabled_output(filled, "Attribute"), keep.inputs[0])
        links.new(keep.outputs["Value"], instance.inputs["Selection"])
    return group


def build_material(name: str, color_attribute: str = COLOR_ATTRIBUTE) -> bpy.types.Material:
    """Attribute ``color_attribute`` (linear RGBA) -> Principled BSDF base colour and emission."""
    material = bpy.data.materials.new(name)
    material[TAG] = True
    compat.use_nodes(material)
    nodes, links = material.node_tree.nodes, material.node_tree.links
    nodes.clear()
    read = nodes.new("ShaderNodeAttribute")
    read.attribute_type = "GEOMETRY"
    read.attribute_name = color_attribute
    shader = nodes.new("ShaderNodeBsdfPrincipled")
    shader.inputs["Roughness"].default_value = 0.6
    shader.inputs["Emission Strength"].default_value = 0.35
    out = nodes.new("ShaderNodeOutputMaterial")
    for x, node in enumerate((read, shader, out)):
        node.location = (300 * x, 0)
    links.new(read.outputs["Color"], shader.inputs["Base Color"])
    links.new(read.outputs["Color"], compat.emission_color_input(shader))
    links.new(shader.outputs["BSDF"], out.inputs["Surface"])
    return material


def write_colors(mesh, colors: np.ndarray):
    """Store linear RGBA (N, 4) as :data:`COLOR_ATTRIBUTE` and make it the active colour
    (remembering the previous active colour for :func:`clear`)."""
    attributes = mesh.attributes
    previous = attributes.active_color
    if previous is not None and previous.name != COLOR_ATTRIBUTE and _PREVIOUS_COLOR not in mesh:
        mesh[_PREVIOUS_COLOR] = previous.name
    attribute = bridge.write_attribute(attributes, COLOR_ATTRIBUTE, "FLOAT_COLOR", colors)
    compat.set_active_color(attributes, attribute)
    return attribute


def _view_shadings(context):
    """The shading settings of every 3D view in the open windows (none in background mode)."""
    window_manager = getattr(context, "window_manager", None)
    for window in getattr(window_manager, "windows", ()):
        for area in window.screen.areas:
            for space in area.spaces:
                if space.type == "VIEW_3D":
                    yield space.shading


def _colour_by_attribute(context, scene) -> None:
    if _PREVIOUS_SHADING not in scene:
        scene[_PREVIOUS_SHADING] = scene.display.shading.color_type
    scene.display.shading.color_type = "VERTEX"  # "Attribute" in the UI
    for shading in _view_shadings(context):
        shading.color_type = "VERTEX"


def _restore_shading(context, scene) -> None:
    if any(is_shown(obj) for obj in scene.objects):
        return
    previous = scene.get(_PREVIOUS_SHADING, "MATERIAL")
    scene.display.shading.color_type = previous
    for shading in _view_shadings(context):
        if shading.color_type == "VERTEX":
            shading.color_type = previous
    if _PREVIOUS_SHADING in scene:
        del scene[_PREVIOUS_SHADING]


def show(obj, mode: str, radius: float | None = None, context=None) -> dict:
    """Colour ``obj``'s points by the attribute of ``mode`` (replacing an earlier display).

    Raises ValueError when the object is not a mesh or lacks the attribute.
    """
    if mode not in MODES:
        raise ValueError(f"unknown display mode {mode!r}")
    if obj is None or obj.type != "MESH":
        raise ValueError("the display needs a mesh object")
    name = MODES[mode]
    attribute = obj.data.attributes.get(name)
    if attribute is None or attribute.domain != "POINT":
        hint = "Detect Holes" if mode == "PROBABILITY" else "Fill Holes"
        raise ValueError(f"{obj.name!r} has no point attribute {name!r}: run {hint} first")
    values = bridge.read_attribute(attribute).astype(np.float32)
    low, high = value_range(mode, values)
    context = context or bpy.context
    clear(obj, context)
    write_colors(obj.data, palette_colors(mode, values, low, high))
    base = f"{MODIFIER} {obj.name}"
    material = build_material(base)
    group = build_node_group(base, material)
    modifier = obj.modifiers.new(MODIFIER, "NODES")
    modifier.node_group = group
    modifier[compat.group_inputs(group)["Radius"].identifier] = float(radius if radius is not None else point_radius(obj))
    _colour_by_attribute(context, context.scene)
    obj.data.update()
    return {"attribute": name, "low": low, "high": high, "material": material, "node_group": group, "modifier": modifier}


def clear(obj, context=None) -> None:
    """Remove the "Mend Display" modifier, the colour attribute, and the node group and material
    (if Mend made them and nothing else uses them); restore the active colour and, when no
    object shows a Mend display any more, the Solid view colouring. Nothing else is touched."""
    if obj is None or obj.type != "MESH":
        return
    context = context or bpy.context
    mesh = obj.data
    modifier = obj.modifiers.get(MODIFIER)
    group = modifier.node_group if modifier is not None else None
    if modifier is not None:
        obj.modifiers.remove(modifier)
    colors = mesh.attributes.get(COLOR_ATTRIBUTE)
    if colors is not None:
        mesh.attributes.remove(colors)
        previous = mesh.attributes.get(mesh.get(_PREVIOUS_COLOR, ""))
        if previous is not None and previous.data_type in ("BYTE_COLOR", "FLOAT_COLOR"):
            compat.set_active_color(mesh.attributes, previous)
    if _PREVIOUS_COLOR in mesh:
        del mesh[_PREVIOUS_COLOR]
    if modifier is not None:
        _restore_shading(context, context.scene)
    if group is None or not group.get(TAG) or group.users:
        return
    materials = [node.inputs["Material"].default_value for node in group.nodes if node.bl_idname == "GeometryNodeSetMaterial"]
    bpy.data.node_groups.remove(group)
    for material in materials:
        if material is not None and material.get(TAG) and not material.users:
            bpy.data.materials.remove(material)
