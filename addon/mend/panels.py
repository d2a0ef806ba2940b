"""The "Mend" tab of the 3D View sidebar.

``MEND_PT_main`` shows the active object and the import/export buttons. Sub-panels (Detect,
Fill, Display, Advanced) attach to it later with ``bl_parent_id = "MEND_PT_main"``.
``MEND_OT_compute_normals`` lives here until Mend has an operators module.
"""

import bpy
from bpy.props import IntProperty

from . import api, bridge


class MEND_OT_compute_normals(bpy.types.Operator):
    """Estimate point normals (PCA of the k nearest neighbours, consistently oriented) into the "mend_normal" attribute"""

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
        obj = context.active_object
        if obj is None or obj.type not in {"MESH", "POINTCLOUD"}:
            cls.poll_message_set("The active object must be a mesh or a point cloud")
            return False
        if obj.mode != "OBJECT":
            cls.poll_message_set("Only in Object Mode")
            return False
        return True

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
    "MESH_FACES": ("Mesh with faces: its vertices are the points", "MESH_DATA"),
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
            column.label(text=f"{info['faces']:,} faces (ignored)")
        if info["normal_attribute"]:
            column.label(text=f"Normals: {bridge.NORMAL_ATTRIBUTE}", icon="CHECKMARK")
        elif info["normals"]:
            column.label(text="Normals: vertex normals of the faces", icon="CHECKMARK")
        else:
            column.label(text="Normals: none", icon="X")

        column = layout.column(align=True)
        column.prop(obj.mend, "normal_k")
        column.operator(MEND_OT_compute_normals.bl_idname, icon="NORMALS_VERTEX").k = obj.mend.normal_k


CLASSES = (MEND_OT_compute_normals, MEND_PT_main)
