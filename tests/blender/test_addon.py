"""The Mend add-on inside Blender: registration, sidebar, PLY import/export, normals.

Test PLY files are written byte by byte here (numpy structured arrays), and exported files are
parsed by the small reader below, so these tests do not trust mend.read_ply/write_ply to check
themselves.
"""

import bpy
import numpy as np
import pytest

import mend
from mend import bridge, io_ply, panels

_PLY_TYPES = {"char": "i1", "uchar": "u1", "short": "i2", "ushort": "u2", "int": "i4", "uint": "u4", "float": "f4", "double": "f8",
              "int8": "i1", "uint8": "u1", "int16": "i2", "uint16": "u2", "int32": "i4", "uint32": "u4", "float32": "f4", "float64": "f8"}
_PLY_NAMES = {"i1": "char", "u1": "uchar", "i2": "short", "u2": "ushort", "i4": "int", "u4": "uint", "f4": "float", "f8": "double"}

N = 500


def write_binary_ply(path, columns: dict, comment="made by test_addon"):
    """A binary little-endian PLY with one vertex property per (name -> 1-D array) entry."""
    header = ["ply", "format binary_little_endian 1.0", f"comment {comment}", f"element vertex {len(next(iter(columns.values())))}"]
    header += [f"property {_PLY_NAMES[np.asarray(v).dtype.str[1:]]} {name}" for name, v in columns.items()]
    table = np.empty(len(next(iter(columns.values()))), dtype=[(name, "<" + np.asarray(v).dtype.str[1:]) for name, v in columns.items()])
    for name, values in columns.items():
        table[name] = values
    with open(path, "wb") as f:
        f.write(("\n".join(header) + "\nend_header\n").encode("ascii"))
        f.write(table.tobytes())


def read_vertex_table(path) -> dict:
    """name -> 1-D array (the file's type) of the vertex element of a PLY file, in file order.

    Handles ascii and binary little-endian files whose first element is "vertex".
    """
    data = open(path, "rb").read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    lines = data[:end].decode("ascii").splitlines()
    assert lines[0] == "ply"
    fmt = next(line.split()[1] for line in lines if line.startswith("format "))
    count = next(int(line.split()[2]) for line in lines if line.startswith("element vertex "))
    properties, element = [], None
    for line in lines:
        words = line.split()
        if words[0] == "element":
            assert element is not None or words[1] == "vertex", "the vertex element must come first"
            element = words[1]
        elif words[0] == "property" and element == "vertex":
            properties.append((words[2], _PLY_TYPES[words[1]]))
    if fmt == "ascii":
        rows = [row.split() for row in data[end:].decode("ascii").splitlines()[:count]]
        return {name: np.array([row[i] for row in rows], dtype=np.float64 if t[0] == "f" else np.int64).astype(t)
                for i, (name, t) in enumerate(properties)}
    assert fmt == "binary_little_endian"
    table = np.frombuffer(data, dtype=[(name, "<" + t) for name, t in properties], count=count, offset=end)
    return {name: table[name].astype(t) for name, t in properties}


def scan_columns(n=N, seed=3) -> dict:
    """Columns of a fake scan: float positions and normals, uchar colour, int label, a double
    and one column of every other PLY type (with values that need the full range)."""
    rng = np.random.default_rng(seed)
    positions = rng.normal(size=(n, 3)).astype(np.float32)
    normals = positions / np.linalg.norm(positions, axis=1, keepdims=True)
    return {
        "x": positions[:, 0], "y": positions[:, 1], "z": positions[:, 2],
        "nx": normals[:, 0], "ny": normals[:, 1], "nz": normals[:, 2],
        "red": rng.integers(0, 256, n).astype(np.uint8),
        "green": rng.integers(0, 256, n).astype(np.uint8),
        "blue": rng.integers(0, 256, n).astype(np.uint8),
        "label": rng.integers(-(2**31), 2**31 - 1, n).astype(np.int32),
        "gps_time": rng.uniform(1e8, 2e8, n),  # float64: needs more than float32
        "quality": rng.integers(-128, 128, n).astype(np.int8),
        "intensity": rng.integers(0, 65536, n).astype(np.uint16),
        "return": rng.integers(-32768, 32768, n).astype(np.int16),
        "point_id": rng.integers(0, 2**32, n, dtype=np.uint64).astype(np.uint32),
        "scalar": rng.normal(size=n).astype(np.float32),
    }


def blender_values(obj, name):
    return bridge.read_attribute(obj.data.attributes[name])


def import_ply(path):
    before = set(bpy.data.objects)
    assert bpy.ops.mend.import_ply(filepath=str(path)) == {"FINISHED"}
    (obj,) = set(bpy.data.objects) - before
    return obj


@pytest.fixture
def scan_file(tmp_path):
    columns = scan_columns()
    path = tmp_path / "scan.ply"
    write_binary_ply(path, columns)
    return path, columns


# --------------------------------------------------------------------------- registration


def _registered_state():
    return {
        "classes": [cls.is_registered for cls in mend.addon.CLASSES],
        "object_property": hasattr(bpy.types.Object, "mend"),
        "import_menu": io_ply.menu_import in bpy.types.TOPBAR_MT_file_import._dyn_ui_initialize(),
        "export_menu": io_ply.menu_export in bpy.types.TOPBAR_MT_file_export._dyn_ui_initialize(),
        "operator": hasattr(bpy.types, "MEND_OT_import_ply"),
    }


def test_register_unregister_twice():
    registered = {"classes": [True] * len(mend.addon.CLASSES), "object_property": True, "import_menu": True,
                  "export_menu": True, "operator": True}
    unregistered = {"classes": [False] * len(mend.addon.CLASSES), "object_property": False, "import_menu": False,
                    "export_menu": False, "operator": False}
    assert _registered_state() == registered  # by the fixture
    for _ in range(2):
        mend.unregister()
        assert _registered_state() == unregistered
        mend.register()
        assert _registered_state() == registered
    menu = bpy.types.TOPBAR_MT_file_import._dyn_ui_initialize()
    assert menu.count(io_ply.menu_import) == 1


def test_sidebar_panel_in_mend_tab():
    panel = bpy.types.MEND_PT_main
    assert panel.is_registered
    assert (panel.bl_space_type, panel.bl_region_type, panel.bl_category) == ("VIEW_3D", "UI", "Mend")
    assert panels.MEND_PT_main in mend.addon.CLASSES


class FakeLayout:
    """Records what a panel draws (UILayout cannot be made outside a drawing region)."""

    def __init__(self, log=None):
        self.log = [] if log is None else log
        self.layout = self

    def _nested(self, *args, **kwargs):
        return FakeLayout(self.log)

    row = column = box = _nested

    def label(self, text="", icon="NONE"):
        self.log.append(("label", text))

    def prop(self, data, name, **kwargs):
        getattr(data, name)
        self.log.append(("prop", name))

    def operator(self, idname, text="", icon="NONE"):
        category, name = idname.split(".")
        assert hasattr(bpy.types, f"{category.upper()}_OT_{name}"), f"{idname} is not registered"
        self.log.append(("operator", idname))
        return type("Properties", (), {})()


def _draw_main_panel():
    panel = FakeLayout()
    bpy.types.MEND_PT_main.draw(panel, bpy.context)
    return panel.log


def test_main_panel_draws_every_kind_of_object(scan_file):
    assert ("label", "No active object") in _draw_main_panel()
    obj = import_ply(scan_file[0])
    log = _draw_main_panel()
    assert ("label", "scan") in log and (("label", f"{N:,} points")) in log
    assert ("label", "Point cloud (mesh of loose vertices)") in log
    assert ("label", f"Normals: {bridge.NORMAL_ATTRIBUTE}") in log
    assert {("operator", "mend.import_ply"), ("operator", "mend.export_ply"), ("operator", "mend.compute_normals"),
            ("prop", "normal_k")} <= set(log)
    obj.data.attributes.remove(obj.data.attributes[bridge.NORMAL_ATTRIBUTE])
    assert ("label", "Normals: none") in _draw_main_panel()
    bpy.ops.mesh.primitive_cube_add()
    log = _draw_main_panel()
    assert ("label", "Mesh with faces: holes from its boundary edges") in log
    assert ("label", "6 faces (filled with new faces)") in log
    camera = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    bpy.context.scene.collection.objects.link(camera)
    bpy.context.view_layer.objects.active = camera
    assert ("label", "A camera object, not a point cloud") in _draw_main_panel()


def test_menu_entries_call_mend_operators():
    assert io_ply.menu_import in bpy.types.TOPBAR_MT_file_import._dyn_ui_initialize()
    assert io_ply.menu_export in bpy.types.TOPBAR_MT_file_export._dyn_ui_initialize()
    assert bpy.ops.mend.import_ply.idname() == "MEND_OT_import_ply"
    assert bpy.ops.mend.export_ply.idname() == "MEND_OT_export_ply"
    assert bpy.ops.mend.import_ply.get_rna_type().properties["filter_glob"].default == "*.ply"

    class Recorder:  # stands in for the menu's UILayout
        def __init__(self):
            self.layout, self.calls = self, []

        def operator(self, idname, text=""):
            self.calls.append((idname, text))

    menu = Recorder()
    io_ply.menu_import(menu, bpy.context)
    io_ply.menu_export(menu, bpy.context)
    assert menu.calls == [("mend.import_ply", "PLY point cloud (Mend) (.ply)"), ("mend.export_ply", "PLY point cloud (Mend) (.ply)")]


def test_object_settings_saved_with_blend(tmp_path, scan_file):
    obj = import_ply(scan_file[0])
    obj.mend.normal_k = 7
    blend = tmp_path / "saved.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.wm.open_mainfile(filepath=str(blend))
    assert bpy.data.objects["scan"].mend.normal_k == 7


# --------------------------------------------------------------------------- import


def test_import_keeps_points_normals_and_every_attribute(scan_file):
    path, columns = scan_file
    obj = import_ply(path)
    assert obj.type == "MESH" and obj.name == "scan"
    assert bpy.context.view_layer.objects.active == obj
    mesh = obj.data
    assert (len(mesh.vertices), len(mesh.edges), len(mesh.polygons)) == (N, 0, 0)

    positions = np.stack([columns[c] for c in "xyz"], axis=1)
    assert np.array_equal(bridge.get_positions(obj), positions)
    normals = np.stack([columns[c] for c in ("nx", "ny", "nz")], axis=1)
    attribute = mesh.attributes[bridge.NORMAL_ATTRIBUTE]
    assert (attribute.data_type, attribute.domain) == ("FLOAT_VECTOR", "POINT")
    assert np.array_equal(blender_values(obj, bridge.NORMAL_ATTRIBUTE), normals)

    expected_types = {"red": "INT", "green": "INT", "blue": "INT", "label": "INT", "gps_time": "FLOAT", "quality": "INT8",
                      "intensity": "INT", "return": "INT", "point_id": "INT", "scalar": "FLOAT"}
    for name, data_type in expected_types.items():
        attribute = mesh.attributes[name]
        assert (attribute.data_type, attribute.domain) == (data_type, "POINT"), name
        values = blender_values(obj, name)
        if name == "gps_time":
            assert np.array_equal(values, columns[name].astype(np.float32))
        elif name == "point_id":  # uint32 kept bit for bit in an INT attribute
            assert np.array_equal(values.view(np.uint32), columns[name])
        else:
            assert np.array_equal(values, columns[name]), name

    color = mesh.attributes[bridge.DISPLAY_COLOR_ATTRIBUTE]
    assert color.data_type == "BYTE_COLOR"
    rgba = np.stack([columns["red"], columns["green"], columns["blue"], np.full(N, 255, np.uint8)], axis=1)
    assert np.array_equal(blender_values(obj, bridge.DISPLAY_COLOR_ATTRIBUTE), rgba)
    assert mesh.attributes.active_color.name == bridge.DISPLAY_COLOR_ATTRIBUTE


def test_reserved_attribute_name_is_renamed_and_exported_back(tmp_path):
    rng = np.random.default_rng(1)
    columns = {"x": rng.random(10, np.float32), "y": rng.random(10, np.float32), "z": rng.random(10, np.float32),
               "id": np.arange(10, dtype=np.int32), "position": rng.random(10, np.float32),
               "normal": rng.random(10, np.float32), "material_index": np.arange(10, dtype=np.uint8),
               "ply_normal": np.arange(10, dtype=np.int16)}
    write_binary_ply(tmp_path / "ids.ply", columns)
    obj = import_ply(tmp_path / "ids.ply")
    assert np.array_equal(blender_values(obj, "id"), columns["id"])  # Blender's built-in INT "id" takes it
    assert np.array_equal(blender_values(obj, "ply_position"), columns["position"])
    assert np.array_equal(blender_values(obj, "ply_material_index"), columns["material_index"])
    assert np.array_equal(blender_values(obj, "ply_normal"), columns["normal"])
    assert np.array_equal(blender_values(obj, "ply_ply_normal"), columns["ply_normal"])
    assert bpy.ops.mend.export_ply(filepath=str(tmp_path / "out.ply")) == {"FINISHED"}
    written = read_vertex_table(tmp_path / "out.ply")
    assert sorted(written) == sorted(columns)
    for name, values in columns.items():
        assert written[name].tobytes() == values.tobytes(), name


@pytest.mark.parametrize("content", [b"definitely not a ply file\n", b"ply\nformat binary_little_endian 1.0\nelement vertex 10\n"
                                     b"property float x\nproperty float y\nproperty float z\nend_header\n\x00\x00"],
                         ids=["not_ply", "truncated"])
def test_import_of_garbage_reports_error_and_creates_nothing(tmp_path, content):
    path = tmp_path / "garbage.ply"
    path.write_bytes(content)
    with pytest.raises(RuntimeError, match="Cannot import garbage.ply"):
        bpy.ops.mend.import_ply(filepath=str(path))
    assert len(bpy.data.objects) == 0 and len(bpy.data.meshes) == 0


def test_import_of_missing_file_reports_error(tmp_path):
    with pytest.raises(RuntimeError, match="Cannot import"):
        bpy.ops.mend.import_ply(filepath=str(tmp_path / "missing.ply"))
    assert len(bpy.data.objects) == 0


# --------------------------------------------------------------------------- export


def _assert_same_table(written: dict, columns: dict, exact=True):
    assert list(written) == list(columns)
    for name, values in columns.items():
        assert written[name].dtype == values.dtype, name
        if exact:
            assert written[name].tobytes() == values.tobytes(), name
        else:
            assert np.array_equal(written[name], values), name


def test_export_round_trip_keeps_every_vertex_property(tmp_path, scan_file):
    import_ply(scan_file[0])
    out = tmp_path / "out.ply"
    assert bpy.ops.mend.export_ply(filepath=str(out), file_format="BINARY") == {"FINISHED"}
    _assert_same_table(read_vertex_table(out), scan_file[1])


def test_ascii_export_round_trip(tmp_path, scan_file):
    import_ply(scan_file[0])
    out = tmp_path / "out_ascii.ply"
    assert bpy.ops.mend.export_ply(filepath=str(out), file_format="ASCII") == {"FINISHED"}
    assert out.read_bytes().startswith(b"ply\nformat ascii 1.0\n")
    _assert_same_table(read_vertex_table(out), scan_file[1], exact=False)


def test_export_keeps_header_comments_and_faces_in_session(tmp_path):
    columns = scan_columns(4)
    path = tmp_path / "quad.ply"
    write_binary_ply(path, columns, comment="scanner XYZ")
    faces = np.zeros(1, dtype=[("n", "u1"), ("v", "<i4", 4)])
    faces["n"], faces["v"] = 4, (0, 1, 2, 3)
    data = path.read_bytes().replace(b"end_header\n", b"element face 1\nproperty list uchar int vertex_indices\nend_header\n")
    path.write_bytes(data + faces.tobytes())
    import_ply(path)
    out = tmp_path / "quad_out.ply"
    assert bpy.ops.mend.export_ply(filepath=str(out)) == {"FINISHED"}
    written = out.read_bytes()
    assert b"comment scanner XYZ\n" in written and b"element face 1\n" in written
    assert written.endswith(faces.tobytes())
    _assert_same_table(read_vertex_table(out), columns)


def test_double_coordinates_round_trip_bit_for_bit(tmp_path):
    rng = np.random.default_rng(9)
    columns = {c: rng.uniform(4e5, 5e5, 50) for c in "xyz"}  # georeferenced: float32 is not enough
    columns["intensity"] = rng.integers(0, 65536, 50).astype(np.uint16)
    write_binary_ply(tmp_path / "geo.ply", columns)
    obj = import_ply(tmp_path / "geo.ply")
    assert np.array_equal(bridge.get_positions(obj)[:, 0], columns["x"].astype(np.float32))
    assert bpy.ops.mend.export_ply(filepath=str(tmp_path / "geo_out.ply")) == {"FINISHED"}
    _assert_same_table(read_vertex_table(tmp_path / "geo_out.ply"), columns)


def test_export_after_reload_and_edits(tmp_path, scan_file):
    """Saved and reopened (the PLY metadata is gone, the layout property is not), with a
    changed double, a widened value out of range and a new attribute."""
    obj = import_ply(scan_file[0])
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "edit.blend"))
    bpy.ops.wm.open_mainfile(filepath=str(tmp_path / "edit.blend"))
    obj = bpy.data.objects["scan"]
    attributes = obj.data.attributes
    gps = bridge.read_attribute(attributes["gps_time"])
    gps[0] = 5.0
    bridge.write_attribute(attributes, "gps_time", "FLOAT", gps)
    red = bridge.read_attribute(attributes["red"])
    red[:2] = (300, -4)
    bridge.write_attribute(attributes, "red", "INT", red)
    bridge.write_attribute(attributes, "weight", "FLOAT", np.linspace(0, 1, N))

    out = tmp_path / "edited.ply"
    assert bpy.ops.mend.export_ply(filepath=str(out)) == {"FINISHED"}
    written = read_vertex_table(out)
    columns = dict(scan_file[1])
    columns["gps_time"] = columns["gps_time"].copy()
    columns["gps_time"][0] = 5.0
    columns["red"] = columns["red"].copy()
    columns["red"][:2] = (255, 0)
    columns["weight"] = np.linspace(0, 1, N).astype(np.float32)
    _assert_same_table(written, columns)


def test_export_mesh_with_faces_uses_vertices(tmp_path):
    bpy.ops.mesh.primitive_cube_add()
    cube = bpy.context.active_object
    cloud, notes = bridge.cloud_from_object(cube)
    assert len(cloud) == 8 and cloud.normals.shape == (8, 3)
    assert any("faces" in note for note in notes)
    assert bpy.ops.mend.export_ply(filepath=str(tmp_path / "cube.ply")) == {"FINISHED"}
    written = read_vertex_table(tmp_path / "cube.ply")
    assert len(written["x"]) == 8
    assert np.array_equal(np.stack([written[c] for c in "xyz"], axis=1), bridge.get_positions(cube))


def test_blender_34_point_cloud_datablocks_cannot_be_given_points():
    """Why imports make meshes: PointCloud datablocks exist but start empty and cannot grow."""
    cloud = bpy.data.pointclouds.new("probe")
    assert len(cloud.points) == 0 and not hasattr(cloud.points, "add")
    assert not bridge.POINT_CLOUD_OBJECTS_CREATABLE
    obj = bpy.data.objects.new("probe", cloud)
    assert bridge.describe(obj) == {"kind": "POINTCLOUD", "points": 0, "faces": 0, "normals": False, "normal_attribute": False}


# --------------------------------------------------------------------------- normals


def test_compute_normals_operator(tmp_path):
    rng = np.random.default_rng(5)
    directions = rng.normal(size=(400, 3))
    points = (directions / np.linalg.norm(directions, axis=1, keepdims=True)).astype(np.float32)
    write_binary_ply(tmp_path / "sphere.ply", {"x": points[:, 0], "y": points[:, 1], "z": points[:, 2]})
    obj = import_ply(tmp_path / "sphere.ply")
    assert not bridge.has_normals(obj)
    obj.mend.normal_k = 12
    assert bpy.ops.mend.compute_normals() == {"FINISHED"}
    normals = blender_values(obj, bridge.NORMAL_ATTRIBUTE)
    assert normals.shape == (400, 3)
    assert np.allclose(np.linalg.norm(normals, axis=1), 1, atol=1e-4)
    assert np.abs(np.sum(normals * points, axis=1)).min() > 0.9  # radial on a sphere
    assert np.array_equal(normals, mend.compute_normals(points, k=12))
    assert bridge.describe(obj)["normals"]
    assert {"REGISTER", "UNDO"} <= bpy.types.MEND_OT_compute_normals.bl_options


def test_compute_normals_reports_too_few_points():
    mesh = bpy.data.meshes.new("two")
    mesh.vertices.add(2)
    obj = bpy.data.objects.new("two", mesh)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    with pytest.raises(RuntimeError, match="Cannot compute normals"):
        bpy.ops.mend.compute_normals()
    assert bridge.NORMAL_ATTRIBUTE not in mesh.attributes
