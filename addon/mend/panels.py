"""The "Mend" tab of the 3D View sidebar.

``MEND_PT_main`` shows the active object and the import/export buttons; its sub-panels:

* Detect (``MEND_PT_detect``): the detection options, "Detect Holes", the loops found
  (``MEND_UL_loops``: kind, id, points, diameter, a Fill checkbox; picking one selects its
  points) and check-all / none / holes buttons.
* Fill (``MEND_PT_fill``): the fill options (detail, operator, seed, ...), which holes (checked
  loops or all within diameter bounds), "Fill Holes".
* Display (``MEND_PT_display``): colour by detail / boundary probability / filled, point
  radius, show and back-to-normal buttons.
* Advanced (``MEND_PT_advanced``, closed): the smooth patch's and the detail synthesis's
  options, in sub-panels.

Which options each panel draws is their registry group (:data:`properties.OPTION_GROUPS`).

``MEND_OT_compute_normals`` lives here (it predates the operators module).
"""

import bpy
from bpy.props import IntProperty

from . import api, bridge, display, operators, properties


class MEND_OT_compute_normals(bpy.types.Operator):
    """Estimate point normals (PCA of the k nearest neighbours, consistently oriented) into the normals attribute ("normal", or "mend_normal" before Blender 4.1)"""

    bl_idname = "mend.compute_normals"
    bl_label = "Compute Normals"
    bl_options = {"REGISTER", "UNDO"}

    k: IntProperty(
        name="Neighbours",
        description="Nearest neighbours fitted for each normal; 0 uses the object's Mend setting",
        default=0,
        min=0,
        max=512,
    )

    @classmethod
    def poll(cls, context):
        return operators.active_cloud_poll(cls, context)

    def execute(self, context):
        obj = context.active_object
        k = self.k or obj.mend.normal_k
        try:
            normals = api.compute_normals(bridge.get_positions(obj), k=k)
            bridge.set_normals(obj, normals)
        except ValueError as error:  # mend.InputError too
            self.report({"ERROR"}, f"Cannot compute normals of {obj.name!r}: {error}")
            return {"CANCELLED"}
        self.report({"INFO"}, f"Computed {len(normals):,} normals (k = {k}) into {bridge.NORMAL_ATTRIBUTE!r}")
        return {"FINISHED"}


_KIND_TEXT = {
    "POINTS": ("Point cloud (mesh of loose vertices)", "OUTLINER_DATA_POINTCLOUD"),
    "POINTCLOUD": ("Point cloud object", "OUTLINER_DATA_POINTCLOUD"),
    "MESH_FACES": ("Mesh with faces: holes from its boundary edges", "MESH_DATA"),
}


class MEND_PT_main(bpy.types.Panel):
    bl_idname = "MEND_PT_main"
    bl_label = "Mend"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Mend"

    def draw(self, context):
        layout = self.layout
        row = layout.row(align=True)
        row.operator("mend.import_ply", text="Import PLY", icon="IMPORT")
        row.operator("mend.export_ply", text="Export PLY", icon="EXPORT")

        obj = context.active_object
        info = bridge.describe(obj)
        box = layout.box()
        if info["kind"] is None:
            box.label(text="No active object", icon="INFO")
            return
        if info["kind"] == "OTHER":
            box.label(text=obj.name, icon="OBJECT_DATA")
            box.label(text=f"A {info['type'].lower()} object, not a point cloud", icon="ERROR")
            return
        text, icon = _KIND_TEXT[info["kind"]]
        box.label(text=obj.name, icon=icon)
        column = box.column(align=True)
        column.label(text=f"{info['points']:,} points")
        column.label(text=text)
        if info["kind"] == "MESH_FACES":
            column.label(text=f"{info['faces']:,} faces (filled with new faces)")
        if info["normal_attribute"]:
            column.label(text=f"Normals: {bridge.normal_attribute(obj).name}", icon="CHECKMARK")
        elif info["normals"]:
            column.label(text="Normals: vertex normals of the faces", icon="CHECKMARK")
        else:
            column.label(text="Normals: none", icon="X")

        column = layout.column(align=True)
        column.prop(obj.mend, "normal_k")
        column.operator(MEND_OT_compute_normals.bl_idname, icon="NORMALS_VERTEX").k = obj.mend.normal_k


def _cloud(context):
    """The active object when it is something Mend works on, else None."""
    obj = context.active_object
    return obj if obj is not None and obj.type in {"MESH", "POINTCLOUD"} else None


def group_options(group: str) -> tuple:
    """Names of the registry options of one group, in the registry's order."""
    return tuple(name for name, option in api.OPTIONS.items() if option.group == group)


def _props(layout, settings, names):
    for name in names:
        layout.prop(settings, name)


class _SubPanel:
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Mend"
    bl_parent_id = "MEND_PT_main"

    @classmethod
    def poll(cls, context):
        return _cloud(context) is not None


class MEND_UL_loops(bpy.types.UIList):
    """The loops of the last detection: kind, id, size, and whether Fill Holes fills it."""

    bl_idname = "MEND_UL_loops"

    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index=0):
        row = layout.row(align=True)
        row.prop(item, "fill", text="")
        row.label(text=f"{item.kind.title()} {item.loop_id}", icon="MESH_CIRCLE" if item.kind == "HOLE" else "MOD_EDGESPLIT")
        row.label(text=f"{item.points} pts")
        row.label(text=f"d {item.diameter:.3g}")


class MEND_PT_detect(_SubPanel, bpy.types.Panel):
    bl_idname = "MEND_PT_detect"
    bl_label = "Detect"

    def draw(self, context):
        layout = self.layout
        obj = _cloud(context)
        settings = obj.mend
        column = layout.column(align=True)
        _props(column, settings, tuple(name for name in group_options("detect") if name != "normal_k"))
        layout.operator("mend.detect_holes", icon="VIEWZOOM")
        if not len(settings.loops):
            layout.label(text="No detection yet", icon="INFO")
            return
        if settings.detected_points != bridge.point_count(obj):
            layout.label(text="Points changed since the detection", icon="ERROR")
        holes = sum(record.kind == "HOLE" for record in settings.loops)
        layout.label(text=f"{holes} hole(s), {len(settings.loops) - holes} border(s); spacing {settings.spacing:.3g}")
        layout.template_list("MEND_UL_loops", "", settings, "loops", settings, "loops_index", rows=4)
        row = layout.row(align=True)
        row.operator("mend.check_loops", text="All").action = "ALL"
        row.operator("mend.check_loops", text="None").action = "NONE"
        row.operator("mend.check_loops", text="Holes").action = "HOLES"
        if 0 <= settings.loops_index < len(settings.loops):
            record = settings.loops[settings.loops_index]
            box = layout.box().column(align=True)
            box.label(text=f"{record.kind.title()} {record.loop_id}: {record.points} points (selected)")
            box.label(text=f"Perimeter {record.perimeter:.4g}, diameter {record.diameter:.4g}, area {record.area:.4g}")


class MEND_PT_fill(_SubPanel, bpy.types.Panel):
    bl_idname = "MEND_PT_fill"
    bl_label = "Fill"

    def draw(self, context):
        layout = self.layout
        settings = _cloud(context).mend
        for name in group_options("fill"):
            row = layout.row()
            if name == "operator":  # it also makes the texture that detail_on_every_point writes
                row.active = settings.detail or settings.detail_on_every_point
            elif name == "include_borders":
                row.active = settings.hole_choice == "ALL"
            row.prop(settings, name)
        layout.prop(settings, "hole_choice")
        column = layout.column(align=True)
        column.prop(settings, "min_diameter")
        column.prop(settings, "max_diameter")
        layout.operator("mend.fill_holes", icon="MOD_REMESH")
        if settings.last_report:
            layout.label(text=settings.last_report, icon="INFO")


class MEND_PT_display(_SubPanel, bpy.types.Panel):
    bl_idname = "MEND_PT_display"
    bl_label = "Display"

    def draw(self, context):
        layout = self.layout
        obj = _cloud(context)
        settings = obj.mend
        layout.prop(settings, "display_mode")
        layout.prop(settings, "point_radius")
        row = layout.row(align=True)
        row.operator("mend.display", text="Show", icon="COLOR").mode = "SETTINGS"
        row.operator("mend.display_clear", text="Normal", icon="LOOP_BACK")
        if display.is_shown(obj):
            layout.label(text=f"Modifier {display.MODIFIER!r} active", icon="MODIFIER")


class MEND_PT_advanced(_SubPanel, bpy.types.Panel):
    bl_idname = "MEND_PT_advanced"
    bl_label = "Advanced"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        layout.label(text="Lengths are in point spacings unless noted")


def _advanced_panel(group, label):
    names = group_options(group)

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        _props(layout.column(align=True), _cloud(context).mend, names)

    return type(f"MEND_PT_advanced_{group}", (_SubPanel, bpy.types.Panel), {
        "bl_idname": f"MEND_PT_advanced_{group}", "bl_label": label, "bl_parent_id": "MEND_PT_advanced",
        "bl_options": {"DEFAULT_CLOSED"}, "draw": draw, "properties": names,
    })


#: The sub-panels of Advanced: the groups the Detect and Fill panels do not draw.
ADVANCED_PANELS = tuple(_advanced_panel(group, label) for group, label in properties.OPTION_GROUPS
                        if group not in ("detect", "fill"))

CLASSES = (MEND_OT_compute_normals, MEND_PT_main, MEND_UL_loops, MEND_PT_detect, MEND_PT_fill, MEND_PT_display,
           MEND_PT_advanced, *ADVANCED_PANELS)
