"""One set of names between the CLI and the add-on, normals under Blender's name, colours made in
Blender exported as red/green/blue, the Forward/Up axis options and the atomic export."""

import os
import subprocess

import bpy
import numpy as np
import pytest

from mend import bridge, compat, io_ply
from mend.api import names
from test_addon import import_ply, read_vertex_table, write_binary_ply
from clouds import sphere_with_cap_cut
from test_headless import REPO

MEND_CLI = os.path.join(REPO, "build", "bin", "mend")


def _values(obj, name):
    return bridge.read_attribute(obj.data.attributes[name])


def test_normals_use_the_versions_name_and_either_name_is_read(tmp_path):
    positions, normals = sphere_with_cap_cut(400)
    write_binary_ply(tmp_path / "n.ply", {"x": positions[:, 0], "y": positions[:, 1], "z": positions[:, 2],
                                          "nx": normals[:, 0], "ny": normals[:, 1], "nz": normals[:, 2]})
    obj = import_ply(tmp_path / "n.ply")
    expected = "normal" if bpy.app.version >= (4, 1, 0) else "mend_normal"
    assert bridge.NORMAL_ATTRIBUTE == expected
    assert np.array_equal(_values(obj, expected), normals)
    # The other name (a file from another Blender version, or Blender's own importer) is read too.
    mesh = obj.data
    other = next(name for name in compat.NORMAL_NAMES if name != expected)
    if bpy.app.version >= (4, 1, 0):
        mesh.attributes.remove(mesh.attributes[expected])
        bridge.write_attribute(mesh.attributes, other, "FLOAT_VECTOR", -normals)
        assert np.array_equal(bridge.get_normals(obj), -normals)
        bridge.set_normals(obj, normals)  # writes the version's name and drops the other
        assert other not in mesh.attributes and np.array_equal(_values(obj, expected), normals)
    else:
        assert mesh.attributes.new("normal", "FLOAT_VECTOR", "POINT") is None  # 3.4 reserves it


@pytest.mark.skipif(not os.path.exists(MEND_CLI), reason="needs build/bin/mend (scripts/setup.sh)")
def test_a_file_filled_by_the_cli_imports_displays_and_exports_under_the_same_names(tmp_path):
    positions, normals = sphere_with_cap_cut()
    write_binary_ply(tmp_path / "scan.ply", {"x": positions[:, 0], "y": positions[:, 1], "z": positions[:, 2],
                                             "nx": normals[:, 0], "ny": normals[:, 1], "nz": normals[:, 2]})
    done = subprocess.run([MEND_CLI, "fill", str(tmp_path / "scan.ply"), "-o", str(tmp_path / "filled.ply"), "-q"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    cli = read_vertex_table(tmp_path / "filled.ply")
    assert {names.FILLED, names.HOLE_ID, names.DETAIL} <= set(cli)
    obj = import_ply(tmp_path / "filled.ply")
    for name in (names.FILLED, names.HOLE_ID, names.DETAIL):
        assert np.array_equal(_values(obj, name), cli[name]), name
    for mode in ("DETAIL", "FILLED"):
        assert bpy.ops.mend.display(mode=mode) == {"FINISHED"}
    assert bpy.ops.mend.display_clear() == {"FINISHED"}
    assert bpy.ops.mend.export_ply(filepath=str(tmp_path / "again.ply")) == {"FINISHED"}
    again = read_vertex_table(tmp_path / "again.ply")
    assert list(again) == list(cli)  # same columns, same order
    for name, values in cli.items():
        assert again[name].dtype == values.dtype and np.array_equal(again[name], values), name


def test_detect_and_fill_write_the_cli_names_and_export_filled_as_uchar(tmp_path):
    positions, normals = sphere_with_cap_cut()
    write_binary_ply(tmp_path / "scan.ply", {"x": positions[:, 0], "y": positions[:, 1], "z": positions[:, 2]})
    obj = import_ply(tmp_path / "scan.ply")
    obj.mend.detail = False
    assert bpy.ops.mend.detect_holes() == {"FINISHED"}
    assert bpy.ops.mend.fill_holes() == {"FINISHED"}
    assert {*names.OUTPUTS, bridge.NORMAL_ATTRIBUTE} <= set(obj.data.attributes.keys())
    assert not any(name.startswith("mend_") and name != bridge.NORMAL_ATTRIBUTE for name in obj.data.attributes.keys())
    assert bpy.ops.mend.export_ply(filepath=str(tmp_path / "out.ply")) == {"FINISHED"}
    written = read_vertex_table(tmp_path / "out.ply")
    assert written[names.FILLED].dtype == np.uint8 and written[names.FILLED].sum() == len(written["x"]) - len(positions)
    assert written[names.HOLE_ID].dtype == np.int32
    assert {"nx", "ny", "nz"} <= set(written) and bridge.NORMAL_ATTRIBUTE not in written


@pytest.mark.parametrize("data_type", ["BYTE_COLOR", "FLOAT_COLOR"])
def test_colour_made_in_blender_exports_as_red_green_blue(tmp_path, data_type):
    positions, _ = sphere_with_cap_cut(300)
    write_binary_ply(tmp_path / "p.ply", {"x": positions[:, 0], "y": positions[:, 1], "z": positions[:, 2]})
    obj = import_ply(tmp_path / "p.ply")
    rng = np.random.default_rng(4)
    rgb = rng.integers(0, 256, (len(positions), 3)).astype(np.uint8)
    attribute = obj.data.attributes.new("Color", data_type, "POINT")
    attribute.data.foreach_set("color_srgb", np.concatenate([rgb, np.full((len(rgb), 1), 255)], axis=1).reshape(-1) / 255.0)
    obj.data.attributes.active_color = attribute
    assert bpy.ops.mend.export_ply(filepath=str(tmp_path / "c.ply")) == {"FINISHED"}
    written = read_vertex_table(tmp_path / "c.ply")
    assert "Color_0" not in written and "alpha" not in written  # opaque: no alpha column
    for channel, name in enumerate(("red", "green", "blue")):
        assert written[name].dtype == np.uint8
        assert np.abs(written[name].astype(int) - rgb[:, channel]).max() <= 1, name


def test_axis_options_rotate_on_import_and_back_on_export(tmp_path):
    rng = np.random.default_rng(2)
    positions = rng.normal(size=(200, 3)).astype(np.float32)
    normals = (positions / np.linalg.norm(positions, axis=1, keepdims=True)).astype(np.float32)
    columns = {"x": positions[:, 0], "y": positions[:, 1], "z": positions[:, 2],
               "nx": normals[:, 0], "ny": normals[:, 1], "nz": normals[:, 2]}
    write_binary_ply(tmp_path / "yup.ply", columns)
    # A Y-up file (forward -Z): its y becomes Blender's z, its z Blender's -y.
    assert bpy.ops.mend.import_ply(filepath=str(tmp_path / "yup.ply"), axis_forward="-Z", axis_up="Y") == {"FINISHED"}
    obj = bpy.context.view_layer.objects.active
    blender = bridge.get_positions(obj)
    assert np.allclose(blender, np.stack([positions[:, 0], -positions[:, 2], positions[:, 1]], axis=1), atol=1e-6)
    assert np.allclose(bridge.get_normals(obj), np.stack([normals[:, 0], -normals[:, 2], normals[:, 1]], axis=1), atol=1e-6)
    assert bpy.ops.mend.export_ply(filepath=str(tmp_path / "back.ply"), axis_forward="-Z", axis_up="Y") == {"FINISHED"}
    back = read_vertex_table(tmp_path / "back.ply")
    for name, values in columns.items():
        assert np.allclose(back[name], values, atol=1e-6), name
    assert bpy.ops.mend.export_ply(filepath=str(tmp_path / "zup.ply")) == {"FINISHED"}  # default: as in Blender
    assert np.allclose(read_vertex_table(tmp_path / "zup.ply")["z"], blender[:, 2])


def test_failed_export_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    positions, _ = sphere_with_cap_cut(300)
    write_binary_ply(tmp_path / "p.ply", {"x": positions[:, 0], "y": positions[:, 1], "z": positions[:, 2]})
    import_ply(tmp_path / "p.ply")
    target = tmp_path / "out.ply"
    target.write_bytes(b"the previous export")

    def write_half_then_fail(path, cloud, format=None):
        with open(path, "wb") as f:
            f.write(b"ply\nformat binary_little_endian 1.0\n")
        raise OSError("disk full")

    monkeypatch.setattr(io_ply.api, "write_ply", write_half_then_fail)
    with pytest.raises(RuntimeError, match="disk full"):
        bpy.ops.mend.export_ply(filepath=str(target))
    assert target.read_bytes() == b"the previous export"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.ply", "p.ply"]
    monkeypatch.undo()
    assert bpy.ops.mend.export_ply(filepath=str(target)) == {"FINISHED"}
    assert len(read_vertex_table(target)["x"]) == len(positions)
    assert oct(target.stat().st_mode & 0o777) == oct(0o666 & ~_umask())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.ply", "p.ply"]


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask
