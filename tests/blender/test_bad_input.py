"""Bad input through the add-on: the corpus of tests/python/bad_input_corpus.py as Blender
objects, run through bpy.ops.mend.detect_holes / fill_holes, and its malformed PLY files
through bpy.ops.mend.import_ply. Outcomes as documented in docs/robustness.md: an error is an
operator ERROR report (RuntimeError from bpy.ops in background mode) with the same message as
the Python API, and the object is left exactly as it was; a success keeps the input points
first, in order, bit for bit.
"""

import re
import sys
from pathlib import Path

import bpy
import numpy as np
import pytest

import mend
from mend import bridge

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))
import bad_input_corpus as corpus  # noqa: E402

#: Cases in the operator sweep: every error case and the cheap/odd successes (the rest are
#: covered in tests/python; a fill here runs on the same API).
CASES = sorted(corpus.EXPECTED)


def make_object(case, name="scan"):
    cloud = mend.PointCloud(positions=case["positions"], normals=case["normals"], attributes=case["attributes"])
    obj = bridge.object_from_cloud(cloud, name=name)
    faces = case.get("faces")
    if faces:
        mesh = obj.data
        mesh.loops.add(3 * len(faces))
        mesh.polygons.add(len(faces))
        mesh.loops.foreach_set("vertex_index", np.asarray(faces, dtype=np.int32).reshape(-1))
        mesh.polygons.foreach_set("loop_start", np.arange(0, 3 * len(faces), 3, dtype=np.int32))
        mesh.polygons.foreach_set("loop_total", np.full(len(faces), 3, dtype=np.int32))
        mesh.update(calc_edges=True)
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    return obj


def state(obj):
    mesh = obj.data
    result = {"count": len(mesh.vertices), "positions": bridge.get_positions(obj).tobytes()}
    for attribute in mesh.attributes:
        if attribute.data_type in bridge._ACCESS:
            result[attribute.name] = bridge.read_attribute(attribute).tobytes()
    return result


def assert_input_rows_kept(obj, case):
    n = len(case["positions"])
    positions = bridge.get_positions(obj)
    assert len(positions) >= n
    assert np.array_equal(positions[:n].view(np.uint32), case["positions"].view(np.uint32))
    intensity = bridge.read_attribute(obj.data.attributes["intensity"])
    assert np.array_equal(np.asarray(intensity[:n]).astype(np.uint8), case["attributes"]["intensity"])
    if case["normals"] is not None:
        normals = bridge.read_attribute(obj.data.attributes[bridge.NORMAL_ATTRIBUTE])
        assert np.array_equal(np.asarray(normals[:n], np.float32).view(np.uint32), case["normals"].view(np.uint32))


@pytest.mark.parametrize("operator", ["detect_holes", "fill_holes"])
@pytest.mark.parametrize("name", CASES)
def test_operator(name, operator):
    case = corpus.CLOUD_CASES[name]()
    obj = make_object(case)
    obj.mend.hole_choice = "ALL"  # fill what detection finds (no detection run first)
    before = state(obj)
    outcome, message = corpus.EXPECTED[name][0 if operator == "detect_holes" else 1]
    run = getattr(bpy.ops.mend, operator)
    if outcome == "error":
        job = "Detection" if operator == "detect_holes" else "Fill"
        with pytest.raises(RuntimeError, match=re.compile(f"{job} failed: .*({message})", re.I)) as error:
            run()
        if name in corpus.BAD_ROW:
            assert f"row {corpus.BAD_ROW[name]}" in str(error.value)
        assert state(obj) == before, "a failed run changed the object"
        return
    assert run() == {"FINISHED"}
    assert_input_rows_kept(obj, case)
    n = len(case["positions"])
    if operator == "fill_holes":
        filled = bridge.read_attribute(obj.data.attributes["filled"])
        assert (filled[:n] == 0).all() and (filled[n:] == 1).all()
        assert np.isfinite(bridge.get_positions(obj)).all()
    else:
        assert len(obj.data.vertices) == n
        probability = bridge.read_attribute(obj.data.attributes["boundary_probability"])
        assert np.isfinite(probability).all()


@pytest.mark.parametrize("name", sorted(corpus.FILE_CASES))
def test_import_rejects_malformed_file(tmp_path, name):
    path = tmp_path / f"{name}.ply"
    path.write_bytes(corpus.FILE_CASES[name]())
    objects = set(bpy.data.objects.keys())
    with pytest.raises(RuntimeError, match=re.compile("Cannot import .*(" + corpus.FILE_ERRORS[name] + ")", re.I)):
        bpy.ops.mend.import_ply(filepath=str(path))
    assert set(bpy.data.objects.keys()) == objects, "a failed import left an object behind"


@pytest.mark.parametrize("name", ["nan_coordinate", "mesh_with_faces", "empty", "offset_1e6"])
def test_import_keeps_every_row(tmp_path, name):
    case = corpus.CLOUD_CASES[name]()
    path = tmp_path / f"{name}.ply"
    corpus.write_cloud_ply(path, case)
    assert bpy.ops.mend.import_ply(filepath=str(path)) == {"FINISHED"}
    obj = bpy.context.view_layer.objects.active
    assert len(obj.data.vertices) == len(case["positions"])
    assert_input_rows_kept(obj, case)
