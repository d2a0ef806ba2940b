"""File > Import / Export of PLY point clouds through Mend's own reader and writer.

The import makes a mesh of loose vertices with every vertex property as a point attribute
(mapping: :mod:`mend.bridge`); the export writes the active object back with every point
attribute, under its original name and type when it came from a PLY file.
"""

from pathlib import Path

import bpy
from bpy.props import EnumProperty, StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper

from . import api, bridge

_FORMATS = {"BINARY": "binary_little_endian", "ASCII": "ascii"}


class MEND_OT_import_ply(bpy.types.Operator, ImportHelper):
    """Import a PLY point cloud with all its vertex properties"""

    bl_idname = "mend.import_ply"
    bl_label = "Import PLY Point Cloud"
    bl_options = {"REGISTER", "UNDO"}

    filename_ext = ".ply"
    filter_glob: StringProperty(default="*.ply", options={"HIDDEN"})

    def execute(self, context):
        path = Path(self.filepath)
        try:
            cloud = api.read_ply(str(path))
            obj = bridge.object_from_cloud(cloud, name=path.stem or "PointCloud", collection=context.collection)
        except (OSError, ValueError) as error:  # mend.InputError is a ValueError
            self.report({"ERROR"}, f"Cannot import {path.name}: {error}")
            return {"CANCELLED"}
        for other in context.view_layer.objects:
            other.select_set(False)
        obj.select_set(True)
        context.view_layer.objects.active = obj
        for warning in getattr(getattr(cloud, "_ply", None), "warnings", None) or ():
            self.report({"WARNING"}, f"{path.name}: {warning}")
        extras = ", normals" if cloud.normals is not None else ""
        self.report({"INFO"}, f"Imported {len(cloud):,} points with {len(cloud.attributes)} attributes{extras} from {path.name}")
        return {"FINISHED"}


class MEND_OT_export_ply(bpy.types.Operator, ExportHelper):
    """Export the active object's points with all their attributes as a PLY file"""

    bl_idname = "mend.export_ply"
    bl_label = "Export PLY Point Cloud"
    bl_options = {"REGISTER"}

    filename_ext = ".ply"
    filter_glob: StringProperty(default="*.ply", options={"HIDDEN"})
    file_format: EnumProperty(
        name="Format",
        description="Encoding of the PLY file",
        items=(
            ("BINARY", "Binary", "Binary little-endian: compact and exact"),
            ("ASCII", "ASCII", "Text: readable, larger and slower"),
        ),
        default="BINARY",
    )

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        if obj is None or obj.type not in {"MESH", "POINTCLOUD"}:
            cls.poll_message_set("The active object must be a mesh or a point cloud")
            return False
        return True

    def execute(self, context):
        obj = context.active_object
        path = Path(self.filepath)
        if obj.mode == "EDIT":
            obj.update_from_editmode()  # the mesh data lags behind edit mode
        try:
            cloud, notes = bridge.cloud_from_object(obj)
            api.write_ply(str(path), cloud, format=_FORMATS[self.file_format])
        except (OSError, ValueError) as error:
            self.report({"ERROR"}, f"Cannot export {obj.name!r}: {error}")
            return {"CANCELLED"}
        for note in notes:
            self.report({"WARNING"}, note)
        normals = ", normals" if cloud.normals is not None else ""
        self.report({"INFO"}, f"Exported {len(cloud):,} points with {len(cloud.attributes)} attributes{normals} to {path.name}")
        return {"FINISHED"}


def menu_import(self, context):
    self.layout.operator(MEND_OT_import_ply.bl_idname, text="PLY point cloud (Mend) (.ply)")


def menu_export(self, context):
    self.layout.operator(MEND_OT_export_ply.bl_idname, text="PLY point cloud (Mend) (.ply)")


CLASSES = (MEND_OT_import_ply, MEND_OT_export_ply)
MENUS = ((bpy.types.TOPBAR_MT_file_import, menu_import), (bpy.types.TOPBAR_MT_file_export, menu_export))
