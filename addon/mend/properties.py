"""Per-object Mend settings: ``Object.mend`` (a PointerProperty, saved with the .blend).

``MendObjectSettings`` holds one property per option of the library's option registry
(:data:`mend.OPTIONS`: its name, default, range and help, built when the add-on registers),
the choice of holes to fill, the display settings and the loops of the last detection (a
CollectionProperty of :class:`MendLoop`, shown in a UIList). :func:`api_keywords` turns the
option properties back into the keywords of :func:`mend.detect_holes` and
:func:`mend.fill_holes`.
"""

from __future__ import annotations

import bpy
import numpy as np
from bpy.props import BoolProperty, CollectionProperty, EnumProperty, FloatProperty, IntProperty, StringProperty

from . import api
from .api import names

HOLE_ID_ATTRIBUTE = names.HOLE_ID

#: The panels' sections: (registry group, label), in drawing order.
OPTION_GROUPS = (("detect", "Detect"), ("fill", "Fill"), ("smooth", "Smooth Patch"), ("detail", "Detail Synthesis"))


# --------------------------------------------------------------------------- loops


def _select_loop_points(settings, context):
    """UIList pick -> select the picked loop's points (vertex selection, object or edit mode)."""
    obj = settings.id_data
    index = settings.loops_index
    if not (0 <= index < len(settings.loops)) or obj.type != "MESH":
        return
    from . import bridge  # bpy module; imported here to keep registration order simple

    loop_id = settings.loops[index].loop_id
    mesh = obj.data
    if obj.mode == "EDIT":
        import bmesh

        bm = bmesh.from_edit_mesh(mesh)
        layer = bm.verts.layers.int.get(HOLE_ID_ATTRIBUTE)
        if layer is None:
            return
        for vert in bm.verts:
            vert.select_set(vert[layer] == loop_id)
        bm.select_flush_mode()
        bmesh.update_edit_mesh(mesh, loop_triangles=False, destructive=False)
        return
    attribute = mesh.attributes.get(HOLE_ID_ATTRIBUTE)
    if attribute is None or attribute.domain != "POINT" or attribute.data_type != "INT":
        return
    selected = bridge.read_attribute(attribute) == loop_id
    mesh.vertices.foreach_set("select", selected)
    if len(mesh.edges):
        ends = np.empty(len(mesh.edges) * 2, dtype=np.int32)
        mesh.edges.foreach_get("vertices", ends)
        mesh.edges.foreach_set("select", selected[ends.reshape(-1, 2)].all(axis=1))
    if len(mesh.polygons):
        mesh.polygons.foreach_set("select", np.zeros(len(mesh.polygons), dtype=bool))
    mesh.update()


class MendLoop(bpy.types.PropertyGroup):
    """One boundary loop of the last detection (read-only record, except ``fill``)."""

    loop_id: IntProperty(name="Id", description="Loop id (the value of hole_id on its points)", default=-1)
    kind: EnumProperty(
        name="Kind",
        items=(("HOLE", "Hole", "A hole in the surface"), ("BORDER", "Border", "The outer border of an open scan")),
        default="HOLE",
    )
    points: IntProperty(name="Points", description="Points on the loop")
    perimeter: FloatProperty(name="Perimeter", description="Length of the loop (scene units)", subtype="DISTANCE")
    diameter: FloatProperty(name="Diameter", description="Largest distance between two loop points", subtype="DISTANCE")
    area: FloatProperty(name="Area", description="Area spanned by the loop (estimate of the missing area)")
    fill: BoolProperty(name="Fill", description="Fill this loop when Fill Holes runs with 'Checked loops'", default=True)


# --------------------------------------------------------------------------- settings


def _enum(*items):
    return tuple((key, name, text) for key, name, text in items)


def option_label(option) -> str:
    """The UI label of a registry option: its name in words ("link_radius" -> "Link Radius")."""
    return option.name.replace("_", " ").title()


def option_property(option):
    """The bpy property of one registry option (its default, range and help; a length in
    spacings says so in the tooltip)."""
    description = option.help + (f" (in {option.unit})" if option.unit else "")
    label = option_label(option)
    if option.kind == "flag":
        return BoolProperty(name=label, description=description, default=bool(option.default))
    if option.kind == "choice":
        items = tuple((choice, choice.title(), "") for choice in option.choices)
        return EnumProperty(name=label, description=description, items=items, default=option.default)
    if option.kind == "integer":
        return IntProperty(name=label, description=description, default=int(option.default), min=int(option.minimum),
                           max=int(option.maximum))
    return FloatProperty(name=label, description=description, default=float(option.default), min=float(option.minimum),
                         max=float(option.maximum))


class MendObjectSettings(bpy.types.PropertyGroup):
    """Mend parameters of one point-cloud object (the registry's options are added below)."""

    # -- what the last detection found (written by mend.detect_holes)
    loops: CollectionProperty(type=MendLoop, name="Loops")
    loops_index: IntProperty(name="Active Loop", default=-1, update=_select_loop_points)
    detected_points: IntProperty(name="Detected Points", description="Point count at the last detection", default=0)
    spacing: FloatProperty(name="Spacing", description="Mean point spacing measured by the last detection", default=0.0)

    # -- fill: which holes
    hole_choice: EnumProperty(
        name="Holes",
        description="Which loops Fill Holes fills",
        items=_enum(
            ("CHECKED", "Checked Loops", "The loops ticked in the list of the last detection"),
            ("ALL", "All Holes", "Every detected hole within the diameter bounds (detection runs again)"),
        ),
        default="CHECKED",
    )
    min_diameter: FloatProperty(
        name="Min Diameter", description="Smaller loops are not filled (0: no bound)", default=0.0, min=0.0, subtype="DISTANCE",
    )
    max_diameter: FloatProperty(
        name="Max Diameter", description="Larger loops are not filled (0: no bound)", default=0.0, min=0.0, subtype="DISTANCE",
    )

    # -- display
    display_mode: EnumProperty(
        name="Colour By",
        items=_enum(
            ("DETAIL", "Detail", "Detail texture (detail), diverging blue-white-red"),
            ("PROBABILITY", "Boundary Probability", "boundary_probability, 0 to 1"),
            ("FILLED", "Filled", "New points (filled = 1) against the original ones"),
        ),
        default="DETAIL",
    )
    point_radius: FloatProperty(
        name="Point Radius", description="Radius of the displayed points (0: half the detected spacing)",
        default=0.0, min=0.0, subtype="DISTANCE",
    )
    last_report: StringProperty(name="Last Run", description="What the last Mend operator did", default="")


_FIXED = set(MendObjectSettings.__annotations__)
for _option in api.OPTIONS.values():
    assert _option.name not in _FIXED, f"option {_option.name!r} clashes with a property of the add-on"
    MendObjectSettings.__annotations__[_option.name] = option_property(_option)


def api_keywords(settings, scope: str = "fill") -> dict:
    """The registry options of ``settings`` as keywords of detect_holes (``scope="detect"``:
    the detection options only) or fill_holes (every option)."""
    return {name: getattr(settings, name) for name, option in api.OPTIONS.items()
            if scope == "fill" or option.detection}


CLASSES = (MendLoop, MendObjectSettings)
