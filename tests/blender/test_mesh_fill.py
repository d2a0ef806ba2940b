"""A mesh object with holes cut as faces, filled in place by the operators: new vertices and
new faces stitched to the holes' edges, in one undo step; a soup of faces stays a cloud."""

from collections import Counter

import bpy
import numpy as np

from mend import bridge

from clouds import torus_mesh_with_holes


def make_mesh_object(name="scan"):
    positions, faces = torus_mesh_with_holes()
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(positions.tolist(), [], faces.tolist())
    mesh.update()
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    red = (np.arange(len(positions)) % 200).astype(np.int32)
    bridge.write_attribute(mesh.attributes, "label", "INT", red)
    return obj, positions, faces


def polygons_of(mesh):
    vertex_index = np.empty(len(mesh.loops), np.int32)
    mesh.loops.foreach_get("vertex_index", vertex_index)
    starts = np.empty(len(mesh.polygons), np.int32)
    mesh.polygons.foreach_get("loop_start", starts)
    totals = np.empty(len(mesh.polygons), np.int32)
    mesh.polygons.foreach_get("loop_total", totals)
    return [vertex_index[s:s + t].tolist() for s, t in zip(starts, totals)]


def expect_closed_and_oriented(polygons):
    directed = Counter()
    for polygon in polygons:
        for k in range(len(polygon)):
            directed[(polygon[k], polygon[(k + 1) % len(polygon)])] += 1
    assert max(directed.values()) == 1
    assert [e for e in directed if (e[1], e[0]) not in directed] == []


def test_detect_takes_the_loops_of_the_boundary_edges():
    obj, positions, faces = make_mesh_object()
    assert bpy.ops.mend.detect_holes() == {"FINISHED"}
    assert sorted(record.kind for record in obj.mend.loops) == ["HOLE", "HOLE"]
    assert "boundary edges" in obj.mend.last_report, obj.mend.last_report
    probability = bridge.read_attribute(obj.data.attributes["boundary_probability"])
    assert set(np.unique(probability)) == {0.0, 1.0}


def test_fill_adds_faces_that_close_the_holes():
    obj, positions, faces = make_mesh_object()
    obj.mend.hole_choice = "ALL"
    obj.mend.detail = False
    assert bpy.ops.mend.fill_holes() == {"FINISHED"}
    mesh = obj.data
    n = len(positions)
    assert len(mesh.vertices) > n and len(mesh.polygons) > len(faces)
    assert "0 boundary edges left" in obj.mend.last_report, obj.mend.last_report
    assert np.array_equal(bridge.get_positions(obj)[:n].view(np.uint32), positions.view(np.uint32))
    polygons = polygons_of(mesh)
    assert polygons[: len(faces)] == faces.tolist()
    expect_closed_and_oriented(polygons)
    filled = bridge.read_attribute(mesh.attributes["filled"])
    assert (filled[:n] == 0).all() and (filled[n:] == 1).all()
    label = bridge.read_attribute(mesh.attributes["label"])
    assert np.array_equal(label[:n], np.arange(n) % 200) and len(label) == len(mesh.vertices)
    assert bridge.NORMAL_ATTRIBUTE not in mesh.attributes  # the faces give the normals


def test_checked_loops_fill_only_the_ticked_hole():
    obj, positions, faces = make_mesh_object()
    assert bpy.ops.mend.detect_holes() == {"FINISHED"}
    obj.mend.loops[1].fill = False
    obj.mend.detail = False
    obj.mend.hole_choice = "CHECKED"
    rim = obj.mend.loops[1].points
    assert bpy.ops.mend.fill_holes() == {"FINISHED"}
    assert f"{rim} boundary edges left" in obj.mend.last_report, obj.mend.last_report


def test_fill_is_one_undo_step():
    obj, positions, faces = make_mesh_object()
    obj.mend.hole_choice = "ALL"
    obj.mend.detail = False
    bpy.ops.ed.undo_push(message="before fill")
    assert bpy.ops.mend.fill_holes("EXEC_DEFAULT", True) == {"FINISHED"}
    assert len(bpy.data.objects["scan"].data.polygons) > len(faces)
    bpy.ops.ed.undo()
    mesh = bpy.data.objects["scan"].data
    assert (len(mesh.vertices), len(mesh.polygons)) == (len(positions), len(faces))
    assert polygons_of(mesh) == faces.tolist()


def test_a_soup_of_faces_is_filled_as_a_cloud():
    # faces on a few of the points (every edge in one face): the vertices are the points
    from clouds import sphere_with_cap_cut

    points, normals = sphere_with_cap_cut()
    mesh = bpy.data.meshes.new("soup")
    soup = [(i, i + 1, i + 2) for i in range(0, 300, 3)]
    mesh.from_pydata(points.tolist(), [], soup)
    obj = bpy.data.objects.new("soup", mesh)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    assert bpy.ops.mend.detect_holes() == {"FINISHED"}
    assert [record.kind for record in obj.mend.loops] == ["HOLE"]
    obj.mend.hole_choice = "ALL"
    obj.mend.detail = False
    assert bpy.ops.mend.fill_holes() == {"FINISHED"}
    assert len(obj.data.polygons) == len(soup) and len(obj.data.vertices) > len(points)


def test_new_faces_are_shaded_like_the_mesh():
    obj, positions, faces = make_mesh_object()
    obj.data.polygons.foreach_set("use_smooth", np.ones(len(faces), dtype=bool))
    obj.mend.hole_choice = "ALL"
    obj.mend.detail = False
    assert bpy.ops.mend.fill_holes() == {"FINISHED"}
    smooth = np.zeros(len(obj.data.polygons), dtype=bool)
    obj.data.polygons.foreach_get("use_smooth", smooth)
    assert smooth.all()
