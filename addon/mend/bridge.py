"""bpy <-> numpy: Mend point clouds as Blender data, and back.

Everything goes through ``foreach_get`` / ``foreach_set`` on flat C-ordered arrays; there is no
Python loop over points.

Where a cloud lives in Blender (3.4)
------------------------------------
A cloud becomes a **mesh of loose vertices** (no edges, no faces). Blender 3.4 can create a
``PointCloud`` datablock from Python (``bpy.data.pointclouds.new``) but cannot give it points:
a new one has 0 points, ``PointCloud.points`` has no ``add()``, ``object.convert`` has no
POINTCLOUD target and the new point-cloud object type is an experimental preference. So
:func:`object_from_cloud` always makes a mesh (:data:`POINT_CLOUD_OBJECTS_CREATABLE` is
False), while :func:`cloud_from_object` also reads PointCloud objects (made, say, by geometry
nodes) and meshes with faces (their vertices are the points; a note says so).

Positions are the object's local coordinates (the object transform is not applied either way),
so an import -> export round trip writes the coordinates that were read.

Normals
-------
Loose vertices have no usable vertex normals, so normals are the FLOAT_VECTOR point attribute
:data:`NORMAL_ATTRIBUTE`: ``normal`` from Blender 4.1 on (the name Blender's own PLY importer
writes), ``mend_normal`` in 3.4, which reserves ``normal`` on meshes (``attributes.new`` returns
None). Reading accepts either name (:data:`mend.compat.NORMAL_NAMES`); a mesh with faces and no
such attribute gives its vertex normals instead.

PLY columns as Blender point attributes
---------------------------------------
How every PLY column type, colour, reserved name and the file's metadata map to Blender point
attributes and back is described in ``docs/blender_attributes.md``.
"""

from __future__ import annotations

import json
import uuid

import bpy
import numpy as np

from . import api, compat
from .api import names

NORMAL_ATTRIBUTE = compat.NORMAL_ATTRIBUTE
#: Mend's display colour (written by mend.display; never exported).
DISPLAY_ONLY_ATTRIBUTE = "mend_display_color"
DISPLAY_COLOR_ATTRIBUTE = "Col"
LAYOUT_PROPERTY = "mend_ply"
RENAMED_PREFIX = "ply_"
POINT_CLOUD_OBJECTS_CREATABLE = False  # see the module docstring

_F64_LO = ".mend_f64lo."
_F64_HI = ".mend_f64hi."
_MAX_NAME = 63  # MAX_CUSTOMDATA_LAYER_NAME - 1 in Blender 3.4
_LAYOUT_VERSION = 1

# Blender data type -> (foreach property, components, numpy dtype for foreach_get/set)
_ACCESS = {
    "FLOAT": ("value", 1, np.float32),
    "INT": ("value", 1, np.int32),
    "INT8": ("value", 1, np.int8),
    "BOOLEAN": ("value", 1, np.bool_),
    "FLOAT2": ("vector", 2, np.float32),
    "FLOAT_VECTOR": ("vector", 3, np.float32),
    "FLOAT_COLOR": ("color", 4, np.float32),
    "BYTE_COLOR": ("color_srgb", 4, np.float32),  # sRGB bytes as 0..1; see read_attribute
}

# numpy dtype of a PLY column -> (Blender type, storage kind recorded in the layout)
_STORAGE = {
    np.dtype(np.float32): ("FLOAT", "exact"),
    np.dtype(np.int32): ("INT", "exact"),
    np.dtype(np.int8): ("INT8", "exact"),
    np.dtype(np.uint8): ("INT", "widened"),
    np.dtype(np.int16): ("INT", "widened"),
    np.dtype(np.uint16): ("INT", "widened"),
    np.dtype(np.uint32): ("INT", "bits"),
    np.dtype(np.float64): ("FLOAT", "float64"),
    np.dtype(np.bool_): ("BOOLEAN", "exact"),
}

_COLOR_SPELLINGS = (("red", "green", "blue", "alpha"), ("diffuse_red", "diffuse_green", "diffuse_blue", "diffuse_alpha"))

# PLY metadata by layout id: lives for the Blender session only (it is not bpy data).
_METADATA: dict[str, object] = {}


# --------------------------------------------------------------------------- attributes


def read_attribute(attribute) -> np.ndarray:
    """Values of a Blender attribute: (N,) for scalars, (N, c) for vectors and colours.

    dtypes: FLOAT float32, INT int32, INT8 int8, BOOLEAN bool, FLOAT2/FLOAT_VECTOR/FLOAT_COLOR
    float32, BYTE_COLOR uint8 (the stored sRGB bytes).
    """
    data_type = attribute.data_type
    if data_type not in _ACCESS:
        raise ValueError(f"attribute {attribute.name!r} has unsupported type {data_type}")
    prop, width, dtype = _ACCESS[data_type]
    values = np.empty(len(attribute.data) * width, dtype=dtype)
    attribute.data.foreach_get(prop, values)
    if data_type == "BYTE_COLOR":
        values = np.rint(values * 255.0).astype(np.uint8)
    return values.reshape(-1, width) if width > 1 else values


def write_attribute(attributes, name: str, data_type: str, values, domain: str = "POINT"):
    """Create (or overwrite) attribute ``name`` in ``attributes`` and fill it with ``values``.

    ``values`` has one row per element of ``domain``; BYTE_COLOR takes uint8 (N, 4) (or 0..1
    floats). Returns the attribute. Raises ValueError when Blender refuses the name (a reserved
    built-in such as "normal" or "position") or the type/shape is wrong.
    """
    if data_type not in _ACCESS:
        raise ValueError(f"unsupported attribute type {data_type}")
    prop, width, dtype = _ACCESS[data_type]
    existing = attributes.get(name)
    if existing is not None and (existing.data_type != data_type or existing.domain != domain):
        attributes.remove(existing)
        existing = None
    attribute = existing if existing is not None else attributes.new(name, data_type, domain)
    if attribute is None:
        raise ValueError(f"Blender reserves the attribute name {name!r} (for this type and domain)")
    values = np.asarray(values)
    if data_type == "BYTE_COLOR" and values.dtype == np.uint8:
        values = values.astype(np.float32) / np.float32(255.0)
    flat = np.ascontiguousarray(values, dtype=dtype).reshape(-1)
    expected = len(attribute.data) * width
    if flat.size != expected:
        name = attribute.name
        if existing is None:
            attributes.remove(attribute)
        raise ValueError(f"attribute {name!r}: {flat.size} values for {expected}")
    attribute.data.foreach_set(prop, flat)
    return attribute


def _unique_name(attributes, wanted: str, taken: set[str]) -> str:
    name = wanted[:_MAX_NAME]
    if name not in taken and attributes.get(name) is None and not name.startswith("."):
        return name
    base = (RENAMED_PREFIX + wanted)[:_MAX_NAME - 4]
    name, number = base, 1
    while name in taken or attributes.get(name) is not None:
        name = f"{base}.{number:03d}"
        number += 1
    return name


def _new_point_attribute(attributes, wanted: str, data_type: str, values, taken: set[str]) -> str:
    """Write a point attribute named ``wanted`` or, when Blender reserves it, ``ply_<wanted>``."""
    name = _unique_name(attributes, wanted, taken)
    try:
        attribute = write_attribute(attributes, name, data_type, values)
    except ValueError:
        if attributes.get(name) is not None or name != wanted[:_MAX_NAME]:
            raise  # not a reserved name: a real error
        name = _unique_name(attributes, RENAMED_PREFIX + wanted, taken)
        attribute = write_attribute(attributes, name, data_type, values)
    taken.add(attribute.name)
    return attribute.name


# --------------------------------------------------------------------------- positions, normals


def _data_of(target):
    """The Mesh or PointCloud of an object (or the datablock itself)."""
    data = target.data if isinstance(target, bpy.types.Object) else target
    if not isinstance(data, (bpy.types.Mesh, bpy.types.PointCloud)):
        kind = target.type if isinstance(target, bpy.types.Object) else type(target).__name__
        raise ValueError(f"{target.name!r} is a {kind}, not a mesh or point cloud")
    return data


def point_count(target) -> int:
    data = _data_of(target)
    return len(data.vertices) if isinstance(data, bpy.types.Mesh) else len(data.points)


def get_positions(target) -> np.ndarray:
    """Local coordinates of the points (mesh vertices or PointCloud points), float32 (N, 3)."""
    data = _data_of(target)
    if isinstance(data, bpy.types.Mesh):
        positions = np.empty(len(data.vertices) * 3, dtype=np.float32)
        data.vertices.foreach_get("co", positions)
    else:
        positions = np.empty(len(data.points) * 3, dtype=np.float32)
        data.points.foreach_get("co", positions)
    return positions.reshape(-1, 3)


def set_positions(target, positions) -> None:
    """Overwrite the point coordinates (same count)."""
    data = _data_of(target)
    flat = np.ascontiguousarray(positions, dtype=np.float32).reshape(-1)
    if flat.size != point_count(data) * 3:
        raise ValueError(f"{flat.size // 3} positions for {point_count(data)} points")
    items = data.vertices if isinstance(data, bpy.types.Mesh) else data.points
    items.foreach_set("co", flat)
    _changed(data)


def normal_attribute(target):
    """The point attribute holding the normals (``normal`` or ``mend_normal``), or None."""
    attributes = _data_of(target).attributes
    for name in compat.NORMAL_NAMES:
        attribute = attributes.get(name)
        if attribute is not None and attribute.domain == "POINT" and attribute.data_type == "FLOAT_VECTOR":
            return attribute
    return None


def has_normals(target) -> bool:
    """True when the points carry normals (or are the vertices of a mesh with faces)."""
    data = _data_of(target)
    if normal_attribute(data) is not None:
        return True
    return isinstance(data, bpy.types.Mesh) and len(data.polygons) > 0


def get_normals(target) -> np.ndarray | None:
    """The normals attribute (:func:`normal_attribute`), float32 (N, 3); vertex normals of a mesh
    with faces when it has none; None otherwise."""
    data = _data_of(target)
    attribute = normal_attribute(data)
    if attribute is not None:
        return read_attribute(attribute)
    if isinstance(data, bpy.types.Mesh) and len(data.polygons) > 0:
        normals = np.empty(len(data.vertices) * 3, dtype=np.float32)
        data.vertices.foreach_get("normal", normals)
        return normals.reshape(-1, 3)
    return None


def set_normals(target, normals) -> None:
    """Store normals (N, 3) as the :data:`NORMAL_ATTRIBUTE` point attribute (replacing normals
    stored under the other name)."""
    data = _data_of(target)
    write_attribute(data.attributes, NORMAL_ATTRIBUTE, "FLOAT_VECTOR", normals)
    for name in compat.NORMAL_NAMES:
        other = data.attributes.get(name)
        if name != NORMAL_ATTRIBUTE and other is not None:
            data.attributes.remove(other)
    _changed(data)


def get_triangles(target) -> np.ndarray | None:
    """The faces of a mesh as triangles (Blender's loop triangulation), int32 (T, 3) vertex
    rows; None when the object has no faces."""
    data = _data_of(target)
    if not isinstance(data, bpy.types.Mesh) or not len(data.polygons):
        return None
    data.calc_loop_triangles()
    triangles = np.empty(len(data.loop_triangles) * 3, dtype=np.int32)
    data.loop_triangles.foreach_get("vertices", triangles)
    return triangles.reshape(-1, 3)


def append_triangles(mesh, triangles) -> None:
    """Add triangles (T, 3 vertex rows) after the mesh's polygons, shaded like most of them;
    edges are made for them. Face and corner attributes get their defaults on the new ones."""
    triangles = np.ascontiguousarray(triangles, dtype=np.int32).reshape(-1, 3)
    count = len(triangles)
    if count == 0:
        return
    loops, polygons = len(mesh.loops), len(mesh.polygons)
    shading = "use_smooth" in bpy.types.MeshPolygon.bl_rna.properties
    smooth = np.zeros(polygons, dtype=bool)
    if shading:
        mesh.polygons.foreach_get("use_smooth", smooth)
    vertex_index = np.empty(loops, dtype=np.int32)
    mesh.loops.foreach_get("vertex_index", vertex_index)
    starts = np.empty(polygons, dtype=np.int32)
    mesh.polygons.foreach_get("loop_start", starts)
    totals = np.empty(polygons, dtype=np.int32)
    mesh.polygons.foreach_get("loop_total", totals)
    mesh.loops.add(3 * count)
    mesh.polygons.add(count)
    mesh.loops.foreach_set("vertex_index", np.concatenate([vertex_index, triangles.reshape(-1)]))
    mesh.polygons.foreach_set("loop_start", np.concatenate([starts, loops + 3 * np.arange(count, dtype=np.int32)]))
    if compat.VERSION < (4, 0, 0):  # from 4.0 the sizes follow from the starts
        mesh.polygons.foreach_set("loop_total", np.concatenate([totals, np.full(count, 3, dtype=np.int32)]))
    if shading:
        mostly = bool(polygons) and smooth.mean() >= 0.5
        mesh.polygons.foreach_set("use_smooth", np.concatenate([smooth, np.full(count, mostly)]))
    mesh.update(calc_edges=True)


def _changed(data) -> None:
    """Tell Blender that the geometry of a Mesh or PointCloud changed (redraw, depsgraph)."""
    if isinstance(data, bpy.types.Mesh):
        data.update()
    else:
        data.update_tag()


# --------------------------------------------------------------------------- cloud -> Blender


def _plan_column(key: str, values: np.ndarray, count: int):
    """Check one PointCloud attribute; return (dtype, components). Raises ValueError."""
    if values.ndim not in (1, 2) or len(values) != count:
        raise ValueError(f"attribute {key!r} has shape {values.shape}, expected ({count},) or ({count}, c)")
    if values.dtype not in _STORAGE:
        raise ValueError(f"attribute {key!r} has dtype {values.dtype}, which Mend cannot store in Blender")
    return values.dtype, 1 if values.ndim == 1 else values.shape[1]


def _store_scalar(attributes, wanted: str, values: np.ndarray, taken: set[str]) -> tuple[str, str]:
    """Store one scalar column; return (Blender name, storage kind)."""
    data_type, storage = _STORAGE[values.dtype]
    if storage == "bits":
        name = _new_point_attribute(attributes, wanted, "INT", values.view(np.int32), taken)
    elif storage == "float64":
        name = _new_point_attribute(attributes, wanted, "FLOAT", values.astype(np.float32), taken)
        if len(_F64_LO) + len(name) <= _MAX_NAME:
            halves = np.ascontiguousarray(values).view(np.int32).reshape(-1, 2)
            write_attribute(attributes, _F64_LO + name, "INT", halves[:, 0])
            write_attribute(attributes, _F64_HI + name, "INT", halves[:, 1])
        else:  # name too long for the hidden halves: float32 only
            storage = "float32"
    else:
        name = _new_point_attribute(attributes, wanted, data_type, values, taken)
    return name, storage


def _display_color(cloud_attributes: dict):
    """uint8 (N, 4) display colour from uchar red/green/blue(/alpha) columns, or None."""
    for red, green, blue, alpha in _COLOR_SPELLINGS:
        channels = [cloud_attributes.get(name) for name in (red, green, blue)]
        if all(c is not None and c.ndim == 1 and c.dtype == np.uint8 for c in channels):
            a = cloud_attributes.get(alpha)
            if a is None or a.ndim != 1 or a.dtype != np.uint8:
                a = np.full(len(channels[0]), 255, dtype=np.uint8)
            return np.stack([*channels, a], axis=1)
    return None


def mesh_from_cloud(cloud, name: str = "PointCloud"):
    """A new mesh of loose vertices holding ``cloud``: positions, normals, every attribute.

    Everything is checked before the mesh is created; on a failure no mesh is left behind.
    """
    positions = np.ascontiguousarray(cloud.positions, dtype=np.float32).reshape(-1, 3)
    count = len(positions)
    normals = cloud.normals
    if normals is not None and np.shape(normals) != (count, 3):
        raise ValueError(f"normals have shape {np.shape(normals)}, positions {positions.shape}")
    columns = {key: np.asarray(values) for key, values in (cloud.attributes or {}).items()}
    plans = {key: _plan_column(key, values, count) for key, values in columns.items()}

    mesh = bpy.data.meshes.new(name)
    try:
        mesh.vertices.add(count)
        mesh.vertices.foreach_set("co", positions.reshape(-1))
        attributes = mesh.attributes
        taken: set[str] = set(compat.NORMAL_NAMES)  # a column of that name would read as normals
        if normals is not None:
            write_attribute(attributes, NORMAL_ATTRIBUTE, "FLOAT_VECTOR", normals)
            taken.add(NORMAL_ATTRIBUTE)
        records = []
        for key, values in columns.items():
            dtype, components = plans[key]
            record = {"key": key, "dtype": dtype.name, "components": components}
            if components == 1:
                blender_name, record["storage"] = _store_scalar(attributes, key, values, taken)
                record["names"] = [blender_name]
            elif dtype == np.float32 and components in (2, 3):
                data_type = "FLOAT2" if components == 2 else "FLOAT_VECTOR"
                record["names"] = [_new_point_attribute(attributes, key, data_type, values, taken)]
                record["storage"] = "vector"
            else:
                record["names"], storages = [], []
                for component in range(components):
                    column = np.ascontiguousarray(values[:, component])
                    blender_name, storage = _store_scalar(attributes, f"{key}_{component}", column, taken)
                    record["names"].append(blender_name)
                    storages.append(storage)
                record["storage"] = "split:" + ",".join(storages)
            records.append(record)

        display = None
        color = _display_color(columns)
        if color is not None:
            display = _new_point_attribute(attributes, DISPLAY_COLOR_ATTRIBUTE, "BYTE_COLOR", color, taken)
            compat.set_active_color(attributes, attributes[display])

        layout = {"version": _LAYOUT_VERSION, "attributes": records, "display_color": display}
        metadata = _cloud_metadata(cloud)
        if metadata is not None:
            layout["metadata_id"] = uuid.uuid4().hex
            _METADATA[layout["metadata_id"]] = metadata
        mesh[LAYOUT_PROPERTY] = json.dumps(layout)
        mesh.update()
    except BaseException:
        bpy.data.meshes.remove(mesh)
        raise
    return mesh


def object_from_cloud(cloud, name: str = "PointCloud", collection=None):
    """A new object (mesh of loose vertices, see the module docstring) holding ``cloud``,
    linked to ``collection`` (default: the scene's active collection)."""
    mesh = mesh_from_cloud(cloud, name)
    obj = bpy.data.objects.new(name, mesh)
    if collection is None:
        collection = bpy.context.collection or bpy.context.scene.collection
    collection.objects.link(obj)
    return obj


# --------------------------------------------------------------------------- Blender -> cloud


def _cloud_metadata(cloud):
    """The PointCloud's opaque PLY metadata (``PointCloud._ply``), or None."""
    return getattr(cloud, "_ply", None)


def _metadata_for(metadata, count: int, notes: list):
    """The PLY metadata to write ``count`` points with, or None when it no longer fits.

    Faces, other elements and vertex list properties refer to the file's rows; once points were
    added or deleted they would be written against the wrong rows, so the metadata is dropped.
    """
    if metadata is None or getattr(metadata, "vertex_count", count) == count:
        return metadata
    others = [name for name, _ in getattr(metadata, "elements", []) if name != "vertex"]
    lists = [name for name, kind in getattr(metadata, "vertex_properties", []) if kind.startswith("list ")]
    if not others and not lists:
        return metadata
    dropped = ", ".join([*(f"element {name!r}" for name in others), *(f"list property {name!r}" for name in lists)])
    notes.append(f"the point count changed since import ({metadata.vertex_count} -> {count}): not writing {dropped}")
    return None


def _layout(data) -> dict:
    text = data.get(LAYOUT_PROPERTY)
    if not isinstance(text, str):
        return {"attributes": [], "display_color": None}
    try:
        layout = json.loads(text)
    except json.JSONDecodeError:
        return {"attributes": [], "display_color": None}
    return layout if isinstance(layout, dict) else {"attributes": [], "display_color": None}


def _point_attribute(attributes, name: str):
    attribute = attributes.get(name)
    if attribute is None or attribute.domain != "POINT":
        return None
    return attribute


def _restore_scalar(attributes, name: str, storage: str, dtype: np.dtype):
    """The original column from a Blender attribute stored by :func:`_store_scalar`."""
    attribute = _point_attribute(attributes, name)
    if attribute is None or attribute.data_type not in ("FLOAT", "INT", "INT8", "BOOLEAN"):
        return None
    values = read_attribute(attribute)
    if storage == "bits" and values.dtype == np.int32:
        return values.view(np.uint32)
    if storage == "float64":
        low, high = _point_attribute(attributes, _F64_LO + name), _point_attribute(attributes, _F64_HI + name)
        as_float = values.astype(np.float64)
        if low is None or high is None or low.data_type != "INT" or high.data_type != "INT" or values.dtype != np.float32:
            return as_float
        doubles = np.stack([read_attribute(low), read_attribute(high)], axis=1).reshape(-1).view(np.float64)
        unchanged = doubles.astype(np.float32).view(np.uint32) == values.view(np.uint32)
        return np.where(unchanged, doubles, as_float)
    return _convert(values, dtype)


def _convert(values: np.ndarray, dtype: np.dtype) -> np.ndarray:
    """``values`` as ``dtype``, integers clipped to its range (edited values may exceed it)."""
    if values.dtype == dtype:
        return values
    if np.issubdtype(dtype, np.integer):
        info = np.iinfo(dtype)
        values = np.clip(values, info.min, info.max) if np.issubdtype(values.dtype, np.integer) else values
        if np.issubdtype(values.dtype, np.floating):
            values = np.clip(np.rint(values), info.min, info.max)
    return values.astype(dtype)


def _restore(attributes, record: dict):
    """The PointCloud attribute described by a layout record, or None when it is gone."""
    dtype = np.dtype(record["dtype"])
    names, storage = record["names"], record.get("storage", "exact")
    if storage == "vector":
        attribute = _point_attribute(attributes, names[0])
        if attribute is None or attribute.data_type not in ("FLOAT2", "FLOAT_VECTOR"):
            return None
        return read_attribute(attribute)
    if storage.startswith("split:"):
        parts = [_restore_scalar(attributes, name, kind, dtype) for name, kind in zip(names, storage[6:].split(","))]
        if any(part is None for part in parts):
            return None
        return np.ascontiguousarray(np.stack([_convert(part, dtype) for part in parts], axis=1))
    return _restore_scalar(attributes, names[0], storage, dtype)


_NATURAL = {"BOOLEAN": np.uint8, "BYTE_COLOR": np.uint8}
_NATURAL_BY_NAME = {names.FILLED: np.uint8}  # the CLI's type for Mend's own outputs
_COLOR_TYPES = ("BYTE_COLOR", "FLOAT_COLOR")
_COORDINATE_COLUMNS = {"x", "y", "z", "nx", "ny", "nz"}  # written from positions and normals


def _export_color(attributes, candidates: list, columns: dict):
    """Write the colour attribute made in Blender as uchar red/green/blue(/alpha) columns.

    Takes the active colour attribute when it is a candidate, else the first colour candidate;
    nothing when the cloud already has red/green/blue columns. Returns the attribute used or None.
    """
    if any(name in columns for name in ("red", "green", "blue")):
        return None
    colors = [attribute for attribute in candidates if attribute.data_type in _COLOR_TYPES]
    if not colors:
        return None
    active = attributes.active_color
    chosen = next((attribute for attribute in colors if active is not None and attribute.name == active.name), colors[0])
    srgb = np.empty(len(chosen.data) * 4, dtype=np.float32)
    chosen.data.foreach_get("color_srgb", srgb)
    rgba = np.clip(np.rint(srgb.reshape(-1, 4) * 255.0), 0, 255).astype(np.uint8)
    for channel, name in enumerate(("red", "green", "blue")):
        columns[name] = np.ascontiguousarray(rgba[:, channel])
    if (rgba[:, 3] != 255).any():
        columns["alpha"] = np.ascontiguousarray(rgba[:, 3])
    return chosen


def cloud_from_object(target):
    """A ``mend.PointCloud`` from an object: returns (cloud, notes).

    Reads a mesh (loose vertices; with faces, its vertices, noted) or a PointCloud object.
    Columns recorded at import come back under their names with their original types; other
    point attributes follow with their natural types (module docstring). ``notes`` are
    sentences worth showing the user.
    """
    data = _data_of(target)
    notes = []
    if isinstance(data, bpy.types.Mesh) and len(data.polygons) > 0:
        notes.append(f"{data.name!r} has {len(data.polygons)} faces: using its {len(data.vertices)} vertices as points")
    positions = get_positions(data)
    normals = get_normals(data)
    attributes = data.attributes
    layout = _layout(data)

    columns: dict[str, np.ndarray] = {}
    used = {*compat.NORMAL_NAMES, "position", DISPLAY_ONLY_ATTRIBUTE}
    for record in layout.get("attributes", []):
        try:
            values = _restore(attributes, record)
        except (KeyError, TypeError, ValueError) as error:
            notes.append(f"column {record.get('key')!r} could not be restored ({error}); exported as found")
            continue
        if values is None:
            continue
        columns[record["key"]] = values
        used.update(record["names"])
        used.update(_F64_LO + name for name in record["names"])
        used.update(_F64_HI + name for name in record["names"])
    if layout.get("display_color"):
        used.add(layout["display_color"])

    extra = [attribute for attribute in attributes
             if attribute.name not in used and not attribute.name.startswith(".") and attribute.domain == "POINT"
             and attribute.data_type in _ACCESS]
    color = _export_color(attributes, extra, columns)
    for attribute in extra:
        name = attribute.name
        if attribute == color:
            continue
        if name in columns or name in _COORDINATE_COLUMNS:
            notes.append(f"attribute {name!r} clashes with a PLY column of that name; not exported")
            continue
        values = read_attribute(attribute)
        natural = _NATURAL_BY_NAME.get(name, _NATURAL.get(attribute.data_type, values.dtype))
        columns[name] = _convert(values, np.dtype(natural))

    metadata = _metadata_for(_METADATA.get(layout.get("metadata_id")), len(positions), notes)
    return api.PointCloud(positions=positions, normals=normals, attributes=columns, _ply=metadata), notes


# --------------------------------------------------------------------------- for the UI


def describe(obj) -> dict:
    """What the panel shows about an object: kind, point count, faces, normals. Cheap."""
    if obj is None:
        return {"kind": None}
    if obj.type == "MESH":
        mesh = obj.data
        faces = len(mesh.polygons)
        return {
            "kind": "MESH_FACES" if faces else "POINTS",
            "points": len(mesh.vertices),
            "faces": faces,
            "normals": has_normals(mesh),
            "normal_attribute": normal_attribute(mesh) is not None,
        }
    if obj.type == "POINTCLOUD":
        return {
            "kind": "POINTCLOUD",
            "points": len(obj.data.points),
            "faces": 0,
            "normals": has_normals(obj.data),
            "normal_attribute": normal_attribute(obj.data) is not None,
        }
    return {"kind": "OTHER", "type": obj.type}
