"""File > Import / Export of PLY point clouds through Mend's own reader and writer.

The import makes a mesh of loose vertices with every vertex property as a point attribute
(mapping: :mod:`mend.bridge`); the export writes the active object back with every point
attribute, under its original name and type when it came from a PLY file.

Both take Forward / Up axis options as Blender's own importers do (default Y forward, Z up: the
file's coordinates unchanged); e.g. a Y-up scan imports upright with Forward -Z, Up Y. The
export writes the file atomically: a temporary file in the target's directory, flushed to disk,
then renamed over the target, so a failed export never leaves a half-written file.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import bpy
import numpy as np
from bpy.props import EnumProperty, StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper, axis_conversion, orientation_helper

from . import api, bridge


def axis_matrix(forward: str, up: str, to_blender: bool) -> np.ndarray | None:
    """3x3 rotation from the file's axes (``forward``, ``up``) to Blender's (Y forward, Z up),
    or back when ``to_blender`` is False; None when it is the identity."""
    if to_blender:
        matrix = axis_conversion(from_forward=forward, from_up=up).to_3x3()
    else:
        matrix = axis_conversion(to_forward=forward, to_up=up).to_3x3()
    array = np.array(matrix, dtype=np.float64)
    return None if np.array_equal(array, np.eye(3)) else array


def rotate_cloud(cloud, matrix) -> None:
    """Rotate positions and normals of ``cloud`` in place by ``matrix`` (None: unchanged)."""
    if matrix is None:
        return
    cloud.positions = np.ascontiguousarray(cloud.positions.astype(np.float64) @ matrix.T, dtype=np.float32)
    if cloud.normals is not None:
        cloud.normals = np.ascontiguousarray(cloud.normals.astype(np.float64) @ matrix.T, dtype=np.float32)


def write_atomically(path: Path, cloud, file_format) -> None:
    """api.write_ply into a temporary file beside ``path``, fsync, then rename over ``path``."""
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise OSError(f"no such directory: {directory}")
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=directory)
    os.close(handle)
    try:
        api.write_ply(temporary, cloud, format=file_format)
        with open(temporary, "rb+") as written:
            written.flush()
            os.fsync(written.fileno())
        os.chmod(temporary, 0o666 & ~_umask())
        os.replace(temporary, path)
    except BaseException:
        if os.path.exists(temporary):
            os.remove(temporary)
        raise
    try:  # the rename itself on disk
        descriptor = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(descriptor)
    finally:
        os.close(descriptor)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask

_FORMATS = {"BINARY": "binary_little_endian", "ASCII": "ascii"}


@orientation_helper(axis_forward="Y", axis_up="Z")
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
            rotate_cloud(cloud, axis_matrix(self.axis_forward, self.axis_up, to_blender=True))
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


@orientation_helper(axis_forward="Y", axis_up="Z")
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
            rotate_cloud(cloud, axis_matrix(self.axis_forward, self.axis_up, to_blender=False))
            write_atomically(path, cloud, _FORMATS[self.file_format])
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
