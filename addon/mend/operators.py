"""Detect and fill operators (modal, off the UI thread) and the display toggles.

``mend.detect_holes`` and ``mend.fill_holes`` are :class:`mend.jobs.JobOperator` s: the inputs are
copied to numpy on the main thread (:class:`Inputs`), the native call runs on a worker thread
with a ``mend.Progress`` (synchronously in background mode), and the results are written to the
object on the main thread only after success (:func:`write_detection`, :func:`write_fill`).
Fill Holes with "Checked Loops" fills the loops of the detection that Detect Holes kept for the
object (:func:`kept_detection`), without detecting again. A mesh whose faces make a surface is
filled as a mesh: its holes are the loops of its boundary edges (``mend.detect_mesh_holes``), and
the new vertices come with new faces stitched to each hole's edges (``mend.fill_mesh_holes``);
other objects (loose vertices, point clouds, a soup of faces) are filled as clouds. Every output
is a point attribute:

the names the CLI writes (:mod:`mend.api.names`):

==================== ============ ===============================================
attribute            type         meaning
==================== ============ ===============================================
boundary_probability FLOAT        boundary probability (detect; 0 on new points)
hole_id              INT          loop id on loop points / filled hole on new points, else -1
filled               INT          1 on points added by the fill, 0 on input points
detail               FLOAT        detail texture (fill)
normal (mend_normal) FLOAT_VECTOR normals (new points get the patch normals); name per
                                  version, :data:`mend.compat.NORMAL_ATTRIBUTE`
==================== ============ ===============================================
"""

from __future__ import annotations

import bpy
import numpy as np
from bpy.props import EnumProperty

from . import api, bridge, compat, display, jobs, properties
from .api import names

PROBABILITY_ATTRIBUTE = names.BOUNDARY_PROBABILITY
HOLE_ID_ATTRIBUTE = names.HOLE_ID
FILLED_ATTRIBUTE = names.FILLED
DETAIL_ATTRIBUTE = names.DETAIL
#: Written by the operators themselves (or display only); not handed to fill_holes as attributes
#: to extend.
OUTPUT_ATTRIBUTES = (*names.OUTPUTS, *compat.NORMAL_NAMES, bridge.DISPLAY_ONLY_ATTRIBUTE)

# Blender data type -> dtype of the column handed to fill_holes (BOOLEAN as uint8).
_COLUMN_DTYPE = {
    "FLOAT": np.float32, "INT": np.int32, "INT8": np.int8, "BOOLEAN": np.uint8, "FLOAT2": np.float32,
    "FLOAT_VECTOR": np.float32, "FLOAT_COLOR": np.float32, "BYTE_COLOR": np.uint8,
}


# --------------------------------------------------------------------------- reading


class Inputs:
    """What a job needs from an object, copied on the main thread."""

    def __init__(self, obj, with_attributes: bool):
        self.object_name = obj.name
        self.data_name = obj.data.name
        self.kind = obj.type
        self.positions = np.ascontiguousarray(bridge.get_positions(obj))
        self.normals = bridge.get_normals(obj)
        self.notes = []
        #: the faces as triangles (T, 3) when the object is a mesh with faces, else None
        self.faces = bridge.get_triangles(obj) if obj.type == "MESH" else None
        #: the normals the mesh path takes: a normals attribute only (else the faces' own)
        self.mesh_normals = None
        if self.faces is not None:
            attribute = bridge.normal_attribute(obj)
            self.mesh_normals = None if attribute is None else bridge.read_attribute(attribute)
        self.attributes: dict[str, np.ndarray] = {}
        self.types: dict[str, str] = {}
        if with_attributes:
            for attribute in obj.data.attributes:
                if (attribute.domain != "POINT" or attribute.data_type not in _COLUMN_DTYPE
                        or attribute.name in OUTPUT_ATTRIBUTES or attribute.name == "position"):
                    continue
                values = bridge.read_attribute(attribute)
                self.attributes[attribute.name] = np.ascontiguousarray(values.astype(_COLUMN_DTYPE[attribute.data_type], copy=False))
                self.types[attribute.name] = attribute.data_type

    def __len__(self):
        return len(self.positions)

    def check_unchanged(self, obj):
        """Raise ValueError when the object was changed or replaced while the job ran."""
        if obj is None or obj.name != self.object_name or obj.data is None or obj.data.name != self.data_name:
            raise ValueError(f"object {self.object_name!r} was removed or replaced during the run")
        if bridge.point_count(obj) != len(self.positions):
            raise ValueError(f"{self.object_name!r} changed during the run ({len(self.positions):,} -> "
                             f"{bridge.point_count(obj):,} points)")


def active_cloud_poll(cls, context):
    """Operator poll: the active object is a point cloud (mesh or PointCloud) in Object Mode."""
    obj = context.active_object
    if obj is None or obj.type not in {"MESH", "POINTCLOUD"}:
        cls.poll_message_set("The active object must be a mesh or a point cloud")
        return False
    if obj.mode != "OBJECT":
        cls.poll_message_set("Only in Object Mode")
        return False
    return True


def detect(inputs: Inputs, progress, keywords: dict):
    """The detection of the object: from the boundary edges for a mesh whose faces make a
    surface, else from the points (a soup of faces is taken by its vertices, with a note)."""
    if inputs.faces is not None:
        detection = api.detect_mesh_holes(inputs.positions, inputs.faces, inputs.mesh_normals, progress=progress,
                                          **keywords)
        if detection.mesh["surface"]:
            return detection
        inputs.notes.append(f"the faces of {inputs.data_name!r} do not make a surface: its "
                            f"{len(inputs.positions):,} vertices are the points")
    return api.detect_holes(inputs.positions, inputs.normals, progress=progress, **keywords)


# --------------------------------------------------------------------------- kept detections

#: The last detection of each object, for Fill Holes: object name -> (the HoleDetection, the
#: positions it was detected on). Kept for the Blender session (a .blend cannot hold it).
_DETECTIONS: dict = {}


def keep_detection(obj, detection, positions: np.ndarray) -> None:
    _DETECTIONS[obj.name] = (detection, positions)


def kept_detection(obj, positions: np.ndarray):
    """The detection Detect Holes kept for ``obj`` when it was made on these very positions,
    else None."""
    kept = _DETECTIONS.get(obj.name)
    if kept is None or kept[1].shape != positions.shape or not np.array_equal(kept[1].view(np.uint32), positions.view(np.uint32)):
        return None
    return kept[0]


# --------------------------------------------------------------------------- writing


def write_detection(obj, detection, inputs: Inputs) -> dict:
    """Detection results -> attributes and the loop list of ``obj.mend``. Returns counts."""
    count = len(inputs)
    probability = np.asarray(detection.boundary_probability, dtype=np.float32)
    hole_id = np.asarray(detection.hole_id, dtype=np.int32)
    if probability.shape != (count,) or hole_id.shape != (count,):
        raise ValueError(f"detection gave {probability.shape} probabilities and {hole_id.shape} ids for {count} points")
    data = obj.data
    bridge.write_attribute(data.attributes, PROBABILITY_ATTRIBUTE, "FLOAT", probability)
    bridge.write_attribute(data.attributes, HOLE_ID_ATTRIBUTE, "INT", hole_id)
    settings = obj.mend
    settings.loops.clear()
    holes = borders = 0
    for loop in detection.loops:
        record = settings.loops.add()
        record.loop_id = int(loop.id)
        border = str(loop.kind).lower() == "border"
        record.kind = "BORDER" if border else "HOLE"
        record.points = len(loop.points)
        record.perimeter, record.diameter, record.area = float(loop.perimeter), float(loop.diameter), float(loop.area)
        record.fill = not border
        borders += border
        holes += not border
    settings["loops_index"] = -1  # no update callback: do not select anything yet
    settings.detected_points = count
    settings.spacing = float(getattr(detection, "spacing", 0.0) or 0.0)
    keep_detection(obj, detection, inputs.positions)
    bridge._changed(data)
    return {"holes": holes, "borders": borders}


def fill_columns(result, inputs: Inputs) -> dict:
    """Every array write_fill writes, checked, before anything is written.

    Returns name -> (Blender type, values for N + M points); "positions" is the key of the
    coordinates. Every attribute handed to fill_holes comes back extended to the new points (by
    the library's rule: floats the mean of the nearest input points, others the nearest one's).
    """
    count = len(inputs)
    positions = np.ascontiguousarray(result.positions, dtype=np.float32)
    total = len(positions)
    if positions.shape != (total, 3) or total < count:
        raise ValueError(f"fill gave positions of shape {positions.shape} for {count} input points")
    if not np.array_equal(positions[:count].view(np.uint32), inputs.positions.view(np.uint32)):
        raise ValueError("fill changed input positions")
    added = total - count
    columns = {"positions": ("POSITIONS", positions)}

    def rows(name, values, dtype, width=None):
        values = np.asarray(values)
        shape = (total,) if width is None else (total, width)
        if values.shape != shape:
            raise ValueError(f"fill gave {name} of shape {values.shape}, expected {shape}")
        return np.ascontiguousarray(values, dtype=dtype)

    if result.normals is not None:
        columns[bridge.NORMAL_ATTRIBUTE] = ("FLOAT_VECTOR", rows("normals", result.normals, np.float32, 3))
    columns[FILLED_ATTRIBUTE] = ("INT", rows("filled", result.filled, np.int32))
    columns[HOLE_ID_ATTRIBUTE] = ("INT", rows("hole_id", result.hole_id, np.int32))
    detail = getattr(result, "detail", None)
    if detail is not None:
        columns[DETAIL_ATTRIBUTE] = ("FLOAT", rows("detail", detail, np.float32))

    extended = getattr(result, "attributes", None) or {}
    for name, data_type in inputs.types.items():
        original = inputs.attributes[name]
        values = extended.get(name)
        if values is None or len(values) != total:
            raise ValueError(f"fill gave no values of attribute {name!r} for the new points")
        values = np.asarray(values)
        if values.shape[1:] != original.shape[1:]:
            raise ValueError(f"fill gave attribute {name!r} of shape {values.shape}")
        values = values.astype(original.dtype, copy=False)
        if not np.array_equal(values[:count], original):
            values = np.concatenate([original, values[count:]])  # input rows stay bit-identical
        if data_type == "BOOLEAN":
            values = values.astype(bool)
        columns[name] = (data_type, np.ascontiguousarray(values))
    return columns, added


def write_fill(obj, inputs: Inputs, columns: dict, added: int, previous_probability=None, faces=None):
    """Add the new points (and the new faces, for a mesh fill) to a mesh and write every column
    (main thread, after success)."""
    mesh = obj.data
    mesh.vertices.add(added)
    mesh.vertices.foreach_set("co", columns["positions"][1].reshape(-1))
    attributes = mesh.attributes
    for name, (data_type, values) in columns.items():
        if name == "positions":
            continue
        if name == bridge.NORMAL_ATTRIBUTE:
            bridge.set_normals(mesh, values)
            continue
        bridge.write_attribute(attributes, name, data_type, values)
    if previous_probability is not None:  # new points are inside the surface now
        bridge.write_attribute(attributes, PROBABILITY_ATTRIBUTE, "FLOAT",
                               np.concatenate([previous_probability, np.zeros(added, np.float32)]))
    if faces is not None:
        bridge.append_triangles(mesh, faces)
    settings = obj.mend
    settings.loops.clear()  # the rims changed: the last detection is stale
    _DETECTIONS.pop(obj.name, None)
    settings["loops_index"] = -1
    settings.detected_points = 0
    mesh.update()


def _fill_new_object(context, obj, columns: dict):
    """PointCloud objects cannot grow in Blender 3.4: the filled cloud becomes a new mesh."""
    positions = columns["positions"][1]
    normals = columns.get(bridge.NORMAL_ATTRIBUTE, (None, None))[1]
    attributes = {name: (values.astype(np.uint8) if values.dtype == bool else values)
                  for name, (kind, values) in columns.items() if name not in ("positions", bridge.NORMAL_ATTRIBUTE)}
    new = bridge.object_from_cloud(api.PointCloud(positions=positions, normals=normals, attributes=attributes),
                                   name=f"{obj.name} filled", collection=context.collection)
    new.matrix_world = obj.matrix_world
    return new


# --------------------------------------------------------------------------- operators


class MEND_OT_detect_holes(jobs.JobOperator, bpy.types.Operator):
    """Find the holes and borders of the active point cloud (boundary probability, loops); Esc cancels"""

    bl_idname = "mend.detect_holes"
    bl_label = "Detect Holes"
    bl_options = {"REGISTER", "UNDO"}

    expected_stages = 6
    job_name = "Detection"

    @classmethod
    def poll(cls, context):
        return active_cloud_poll(cls, context)

    def prepare(self, context):
        obj = context.active_object
        inputs = Inputs(obj, with_attributes=False)
        keywords = properties.api_keywords(obj.mend, "detect")
        self._inputs = inputs
        normals = inputs.normals

        def work(progress):
            return detect(inputs, progress, keywords)

        return work

    def finish(self, context, detection, seconds):
        obj = bpy.data.objects.get(self._inputs.object_name)
        self._inputs.check_unchanged(obj)
        counts = write_detection(obj, detection, self._inputs)
        for note in self._inputs.notes:
            self.report({"INFO"}, note)
        mesh = getattr(detection, "mesh", None)
        where = f"{len(self._inputs):,} points"
        if mesh is not None:
            where = (f"the mesh's boundary edges ({mesh['boundary_edges']:,} of {mesh['edges']:,} edges"
                     + "".join(f", {mesh[key]:,} {label}" for key, label in _MESH_DEFECTS if mesh[key]) + ")")
        text = (f"Detected {counts['holes']} hole(s) and {counts['borders']} border(s) in "
                f"{where} ({seconds:.2f} s); closure {detection.closure:.2f} "
                f"({'closed surface: every loop a hole' if abs(detection.closure) >= 0.5 else 'open surface: its longest loop is the border'})")
        subset = len(getattr(detection, "subset_rows", ()))
        if subset:  # white-noise-like sampling: say so, the loops name only the subset's points
            text += (f"; irregular sampling (regularity {detection.sampling_regularity:.2f}): detected on a "
                     f"blue-noise subset of {subset:,} points")
        obj.mend.last_report = text
        self.report({"INFO"}, text)
        return {"FINISHED"}


class MEND_OT_fill_holes(jobs.JobOperator, bpy.types.Operator):
    """Fill the chosen holes of the active point cloud with new points (smooth patch, then detail); Esc cancels"""

    bl_idname = "mend.fill_holes"
    bl_label = "Fill Holes"
    bl_options = {"REGISTER", "UNDO"}

    expected_stages = 8
    job_name = "Fill"

    @classmethod
    def poll(cls, context):
        return active_cloud_poll(cls, context)

    def prepare(self, context):
        obj = context.active_object
        settings = obj.mend
        inputs = Inputs(obj, with_attributes=True)
        keywords = properties.api_keywords(settings, "fill")
        holes = detection = shown = None
        detect_keywords = properties.api_keywords(settings, "detect")
        checked = settings.hole_choice == "CHECKED"
        if checked:
            if not len(settings.loops) or settings.detected_points != len(inputs):
                self.report({"ERROR"}, "Run Detect Holes first (or choose All Holes): no current detection")
                return None
            holes = [record.loop_id for record in settings.loops if record.fill]
            if not holes:
                self.report({"ERROR"}, "No loop is checked in the list")
                return None
            detection = kept_detection(obj, inputs.positions)
            # After a reload the detection is not kept: it is made again (on the worker) and must
            # give the loops the object shows.
            shown = None if detection is not None else _shown_hole_ids(obj)
        keywords.update(
            holes=holes,
            min_diameter=settings.min_diameter or None,
            max_diameter=settings.max_diameter or None,
        )
        self._inputs = inputs
        self._probability = None
        attribute = obj.data.attributes.get(PROBABILITY_ATTRIBUTE)
        if attribute is not None and attribute.domain == "POINT" and attribute.data_type == "FLOAT":
            self._probability = bridge.read_attribute(attribute)
        normals = inputs.normals
        attributes = dict(inputs.attributes)
        loop_count = len(settings.loops)

        def work(progress):
            chosen = detection
            if inputs.faces is not None and chosen is None:
                chosen = detect(inputs, progress, detect_keywords)  # which path, and the loops
            elif checked and chosen is None:
                chosen = api.detect_holes(inputs.positions, normals, progress=progress, **detect_keywords)
            if checked and detection is None:
                if shown is None or len(chosen.loops) != loop_count or not np.array_equal(chosen.hole_id, shown):
                    raise ValueError("the loops shown are not those of the current detection settings: detect again")
            if getattr(chosen, "mesh", None) is not None:
                result = api.fill_mesh_holes(inputs.positions, inputs.faces, inputs.mesh_normals, attributes,
                                             detection=chosen, progress=progress, **keywords)
            else:
                result = api.fill_holes(inputs.positions, normals, attributes, detection=chosen, progress=progress,
                                        **keywords)
            columns, added = fill_columns(result, inputs)  # checks on the worker too
            if getattr(result, "faces", None) is not None and inputs.mesh_normals is None:
                columns.pop(bridge.NORMAL_ATTRIBUTE, None)  # the faces give the mesh its normals
            return result, (columns, added)

        return work

    def finish(self, context, outcome, seconds):
        result, (columns, added) = outcome
        obj = bpy.data.objects.get(self._inputs.object_name)
        self._inputs.check_unchanged(obj)
        holes = getattr(result, "holes", None) or []
        if obj.type == "POINTCLOUD":
            target = _fill_new_object(context, obj, columns)
            where = f" into the new mesh {target.name!r} (Blender 3.4 point clouds cannot grow)"
        else:
            write_fill(obj, self._inputs, columns, added, self._probability, getattr(result, "faces", None))
            target, where = obj, ""
        for note in self._inputs.notes:
            self.report({"INFO"}, note)
        for warning in getattr(result, "warnings", None) or []:
            self.report({"WARNING"}, warning)
        failed = [h for h in holes if _hole_field(h, "error")]
        text = f"Filled {len(holes) - len(failed)} hole(s): {added:,} points added{where} ({seconds:.2f} s)"
        stitched = getattr(result, "stitched", None)
        if stitched is not None:
            faces = len(result.faces)
            text = (f"Filled {len(holes) - len(failed)} hole(s) of the mesh: {added:,} vertices and {faces:,} faces "
                    f"added ({seconds:.2f} s); {result.output_mesh['boundary_edges']:,} boundary edges left")
            if stitched:
                text += (f"; triangle angles min {min(h['min_angle'] for h in stitched):.1f}, median "
                         f"{np.median([h['median_angle'] for h in stitched]):.1f} degrees")
            crossing = sum(h["crossing"] for h in stitched)
            if crossing:
                text += f"; {crossing} new face(s) cross the mesh"
        if failed:
            text += f"; {len(failed)} left unfilled ({_hole_field(failed[0], 'error')})"
        left_open = list(getattr(result, "left_open", None) or [])
        if left_open:
            text += f"; {len(left_open)} loop(s) left open"
        target.mend.last_report = text
        self.report({"WARNING"} if failed else {"INFO"}, text)
        for item in left_open:  # every loop not filled, why, and what would fill it
            self.report({"INFO"}, f"Left open: loop {item['id']} ({item['points']} points): {item['reason']}")
        for hole in holes:  # the shape each patch carries, the detail amplitude and why, any fallback
            if _hole_field(hole, "shape_reason"):
                self.report({"INFO"}, f"Hole {_hole_field(hole, 'id')} shape: {_hole_field(hole, 'shape_reason')}")
            if _hole_field(hole, "detail") and _hole_field(hole, "detail_amplitude"):
                self.report({"INFO"}, f"Hole {_hole_field(hole, 'id')} detail: {_hole_field(hole, 'detail_amplitude')}")
            if _hole_field(hole, "detail_fallback"):
                self.report({"INFO"}, f"Hole {_hole_field(hole, 'id')} kept its smooth patch: "
                                      f"{_hole_field(hole, 'detail_fallback')}")
        return {"FINISHED"}


#: Defects of a mesh's topology the detect report names (key of the report, label).
_MESH_DEFECTS = (("non_manifold_edges", "non-manifold edges"), ("non_manifold_vertices", "non-manifold vertices"),
                 ("inconsistent_edges", "inconsistently oriented edges"),
                 ("degenerate_triangles", "degenerate faces (ignored)"),
                 ("duplicate_triangles", "duplicate faces (ignored)"), ("open_chains", "open boundary chains"),
                 ("chains_closed_along_seams", "boundary chains closed along a non-manifold seam"))


def _shown_hole_ids(obj):
    """The hole_id the object shows (int32 per point), or None."""
    attribute = obj.data.attributes.get(HOLE_ID_ATTRIBUTE)
    if attribute is None or attribute.domain != "POINT" or attribute.data_type != "INT":
        return None
    return np.asarray(bridge.read_attribute(attribute), dtype=np.int32)


def _hole_field(hole, name):
    return hole.get(name) if isinstance(hole, dict) else getattr(hole, name, None)


class MEND_OT_select_loop(bpy.types.Operator):
    """Select the points of one detected loop"""

    bl_idname = "mend.select_loop"
    bl_label = "Select Loop Points"
    bl_options = {"REGISTER", "UNDO"}

    index: bpy.props.IntProperty(name="Index", default=-1, min=-1)

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        return obj is not None and obj.type == "MESH" and len(obj.mend.loops) > 0

    def execute(self, context):
        settings = context.active_object.mend
        index = self.index if self.index >= 0 else settings.loops_index
        if not 0 <= index < len(settings.loops):
            self.report({"ERROR"}, "No such loop")
            return {"CANCELLED"}
        settings.loops_index = index  # the update callback selects
        loop = settings.loops[index]
        self.report({"INFO"}, f"Selected the {loop.points} points of {loop.kind.lower()} {loop.loop_id}")
        return {"FINISHED"}


class MEND_OT_check_loops(bpy.types.Operator):
    """Tick or untick every loop of the list"""

    bl_idname = "mend.check_loops"
    bl_label = "Check Loops"
    bl_options = {"REGISTER", "UNDO"}

    action: EnumProperty(items=(("ALL", "All", "Tick every loop"), ("NONE", "None", "Untick every loop"),
                                ("HOLES", "Holes", "Tick the holes, untick the borders")), default="ALL")

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        return obj is not None and len(obj.mend.loops) > 0

    def execute(self, context):
        for record in context.active_object.mend.loops:
            record.fill = self.action == "ALL" or (self.action == "HOLES" and record.kind == "HOLE")
        return {"FINISHED"}


class MEND_OT_display(bpy.types.Operator):
    """Show the points coloured by a Mend attribute (a "Mend Display" geometry-nodes modifier and material)"""

    bl_idname = "mend.display"
    bl_label = "Show Mend Display"
    bl_options = {"REGISTER", "UNDO"}

    mode: EnumProperty(name="Colour By", items=[(key, name, text) for key, name, text in display.MODES_UI] +
                       [("SETTINGS", "Settings", "The object's Colour By setting")], default="SETTINGS")

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        return obj is not None and obj.type == "MESH"

    def execute(self, context):
        obj = context.active_object
        mode = obj.mend.display_mode if self.mode == "SETTINGS" else self.mode
        try:
            info = display.show(obj, mode)
        except ValueError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        self.report({"INFO"}, f"Showing {obj.name!r} by {info['attribute']} (range {info['low']:.4g} to {info['high']:.4g})")
        return {"FINISHED"}


class MEND_OT_display_clear(bpy.types.Operator):
    """Back to normal display: remove the Mend Display modifier and material"""

    bl_idname = "mend.display_clear"
    bl_label = "Normal Display"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        return obj is not None and display.is_shown(obj)

    def execute(self, context):
        display.clear(context.active_object)
        self.report({"INFO"}, "Mend display removed")
        return {"FINISHED"}


CLASSES = (MEND_OT_detect_holes, MEND_OT_fill_holes, MEND_OT_select_loop, MEND_OT_check_loops, MEND_OT_display,
           MEND_OT_display_clear)
