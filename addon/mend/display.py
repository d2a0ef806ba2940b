"""One-click display of Mend's results: points coloured by an attribute, and back to normal.

:func:`show` adds to a mesh object

* the geometry-nodes modifier ``"Mend Display"`` with its own node group: Group Input ->
  Mesh to Points (radius: a modifier input, about half the point spacing) -> Set Material ->
  Group Output;
* a material whose shader reads the attribute: Attribute (Geometry) -> Map Range -> Color
  Ramp -> Principled BSDF base colour (and emission, so the colours read under any light).

Palettes: detail texture, diverging blue-white-red, symmetric about 0 (like Fig. 1i of the
paper); boundary probability, dark blue -> teal -> yellow over [0, 1]; filled, grey for input
points and orange for new ones.

:func:`clear` removes the modifier, and the node group and material it made when nothing else
uses them. Nothing else on the object is touched. Both datablocks carry the custom property
``"mend_display"`` so that only Mend's own are ever removed.
"""

from __future__ import annotations

import bpy
import numpy as np

from . import api, bridge

MODIFIER = "Mend Display"
TAG = "mend_display"

MODES = {
    "DETAIL": "mend_detail",
    "PROBABILITY": "mend_boundary_probability",
    "FILLED": "mend_filled",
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


def is_shown(obj) -> bool:
    return obj is not None and obj.type == "MESH" and obj.modifiers.get(MODIFIER) is not None


def value_range(mode: str, values: np.ndarray) -> tuple[float, float]:
    """The attribute values mapped to the ends of the palette."""
    if mode == "DETAIL":
        finite = np.abs(values[np.isfinite(values)])
        extent = float(np.percentile(finite, 98)) if finite.size else 0.0
        extent = extent if extent > 0 else (float(finite.max()) if finite.size and finite.max() > 0 else 1.0)
        return -extent, extent
    return 0.0, 1.0


def _spacing(obj) -> float:
    spacing = float(getattr(obj.mend, "spacing", 0.0) or 0.0)
    if spacing <= 0 and len(obj.data.vertices) > 1:
        spacing = api.mean_spacing(bridge.get_positions(obj))
    return spacing if spacing > 0 else 0.01


def point_radius(obj) -> float:
    radius = float(obj.mend.point_radius)
    return radius if radius > 0 else 0.5 * _spacing(obj)


def build_node_group(name: str, material, only_original: bool = False) -> bpy.types.NodeTree:
    """Group Input -> Mesh to Points -> Set Material -> Group Output; input "Radius".

    ``only_original`` keeps the points whose ``mend_filled`` is 0 (all when it is missing): the
    cloud before the fill, for renders."""
    group = bpy.data.node_groups.new(name, "GeometryNodeTree")
    group[TAG] = True
    group.inputs.new("NodeSocketGeometry", "Geometry")
    radius = group.inputs.new("NodeSocketFloatDistance", "Radius")
    radius.default_value, radius.min_value = 0.01, 0.0
    group.outputs.new("NodeSocketGeometry", "Geometry")
    nodes, links = group.nodes, group.links
    source = nodes.new("NodeGroupInput")
    to_points = nodes.new("GeometryNodeMeshToPoints")
    to_points.mode = "VERTICES"
    set_material = nodes.new("GeometryNodeSetMaterial")
    set_material.inputs["Material"].default_value = material
    sink = nodes.new("NodeGroupOutput")
    for x, node in enumerate((source, to_points, set_material, sink)):
        node.location = (220 * x, 0)
    links.new(source.outputs["Geometry"], to_points.inputs["Mesh"])
    links.new(source.outputs["Radius"], to_points.inputs["Radius"])
    links.new(to_points.outputs["Points"], set_material.inputs["Geometry"])
    if only_original:
        filled = nodes.new("GeometryNodeInputNamedAttribute")
        filled.data_type = "FLOAT"
        filled.inputs["Name"].default_value = MODES["FILLED"]
        keep = nodes.new("ShaderNodeMath")
        keep.operation = "LESS_THAN"
        keep.inputs[1].default_value = 0.5
        filled.location, keep.location = (0, -250), (220, -250)
        links.new(filled.outputs["Attribute"], keep.inputs[0])
        links.new(keep.outputs["Value"], to_points.inputs["Selection"])
    links.new(set_material.outputs["Geometry"], sink.inputs["Geometry"])
    return group


def build_material(name: str, attribute: str, mode: str, low: float, high: float) -> bpy.types.Material:
    """Attribute -> Map Range [low, high] -> Color Ramp (the mode's palette) -> BSDF colour."""
    material = bpy.data.materials.new(name)
    material[TAG] = True
    material.use_nodes = True
    nodes, links = material.node_tree.nodes, material.node_tree.links
    nodes.clear()
    read = nodes.new("ShaderNodeAttribute")
    read.attribute_type = "GEOMETRY"
    read.attribute_name = attribute
    remap = nodes.new("ShaderNodeMapRange")
    remap.clamp = True
    remap.inputs["From Min"].default_value = low
    remap.inputs["From Max"].default_value = high
    remap.inputs["To Min"].default_value = 0.0
    remap.inputs["To Max"].default_value = 1.0
    ramp = nodes.new("ShaderNodeValToRGB")
    stops = PALETTES[mode]
    elements = ramp.color_ramp.elements
    while len(elements) > 1:
        elements.remove(elements[-1])
    elements[0].position, elements[0].color = stops[0]
    for position, color in stops[1:]:
        element = elements.new(position)
        element.color = color
    ramp.color_ramp.interpolation = "CONSTANT" if mode == "FILLED" else "LINEAR"
    shader = nodes.new("ShaderNodeBsdfPrincipled")
    shader.inputs["Roughness"].default_value = 0.6
    shader.inputs["Emission Strength"].default_value = 0.35
    out = nodes.new("ShaderNodeOutputMaterial")
    for x, node in enumerate((read, remap, ramp, shader, out)):
        node.location = (260 * x, 0)
    links.new(read.outputs["Fac"], remap.inputs["Value"])
    links.new(remap.outputs["Result"], ramp.inputs["Fac"])
    links.new(ramp.outputs["Color"], shader.inputs["Base Color"])
    links.new(ramp.outputs["Color"], shader.inputs["Emission"])
    links.new(shader.outputs["BSDF"], out.inputs["Surface"])
    material.diffuse_color = stops[-1][1]  # solid-mode viewport colour
    return material


def show(obj, mode: str, radius: float | None = None) -> dict:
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
    clear(obj)
    base = f"{MODIFIER} {obj.name}"
    material = build_material(base, name, mode, low, high)
    group = build_node_group(base, material)
    modifier = obj.modifiers.new(MODIFIER, "NODES")
    modifier.node_group = group
    modifier[group.inputs["Radius"].identifier] = float(radius if radius is not None else point_radius(obj))
    obj.data.update()
    return {"attribute": name, "low": low, "high": high, "material": material, "node_group": group, "modifier": modifier}


def clear(obj) -> None:
    """Remove the "Mend Display" modifier and its node group and material (if Mend made them
    and nothing else uses them). Nothing else is touched."""
    if obj is None or obj.type != "MESH":
        return
    modifier = obj.modifiers.get(MODIFIER)
    if modifier is None:
        return
    group = modifier.node_group
    obj.modifiers.remove(modifier)
    if group is None or not group.get(TAG) or group.users:
        return
    materials = [node.inputs["Material"].default_value for node in group.nodes if node.bl_idname == "GeometryNodeSetMaterial"]
    bpy.data.node_groups.remove(group)
    for material in materials:
        if material is not None and material.get(TAG) and not material.users:
            bpy.data.materials.remove(material)
