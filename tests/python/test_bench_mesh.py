"""The mesh completion benchmark's own parts (bench/mendbench: meshcut, flatfill, meshmetrics,
the triangle rasteriser): known answers on small hand-made meshes. numpy + scipy only."""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))
pytest.importorskip("scipy")

from mendbench import flatfill, holes, mesh, meshcut, meshmetrics, render  # noqa: E402


def polygon_area(xy):
    return flatfill.signed_area_2d(np.asarray(xy, float))


def tri_areas_2d(xy, tris):
    a, b, c = xy[tris[:, 0]], xy[tris[:, 1]], xy[tris[:, 2]]
    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


# a concave polygon (counter-clockwise): a comb with three teeth, 12 corners
COMB = np.array([[0, 0], [6, 0], [6, 3], [5, 3], [5, 1], [4, 1], [4, 3], [2, 3], [2, 1], [1, 1], [1, 3], [0, 3]],
                float)


def test_ear_clipping_of_a_concave_polygon():
    tris, forced = flatfill.ear_clip(COMB)
    assert forced == 0
    assert len(tris) == len(COMB) - 2
    areas = tri_areas_2d(COMB, tris)
    assert (areas > 0).all()  # none inverted
    assert areas.sum() == pytest.approx(polygon_area(COMB))  # 6*3 - 2 notches of 1x2 = 14
    assert polygon_area(COMB) == pytest.approx(14.0)
    # every polygon edge is an edge of exactly one triangle
    edges = {tuple(sorted(e)) for t in tris for e in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0]))}
    assert all(tuple(sorted((i, (i + 1) % 12))) in edges for i in range(12))


def test_ear_clipping_of_a_straight_run_and_a_triangle():
    square = np.array([[0, 0], [1, 0], [2, 0], [2, 2], [0, 2]], float)  # a corner of 180 degrees
    tris, forced = flatfill.ear_clip(square)
    assert len(tris) == 3 and forced == 0
    assert tri_areas_2d(square, tris).sum() == pytest.approx(4.0)
    assert (tri_areas_2d(square, tris) > 0).all()
    tris, _ = flatfill.ear_clip(square[[0, 2, 3]])
    assert tris.tolist() == [[0, 1, 2]]


def test_fill_loop_in_3d_faces_against_the_loop():
    """A planar loop tilted in space: the patch's triangles lie in its plane and run each loop
    edge the other way (as a mesh's face beside the loop runs it)."""
    rot = np.linalg.qr(np.random.default_rng(3).normal(size=(3, 3)))[0]
    xyz = np.concatenate([COMB, np.zeros((len(COMB), 1))], axis=1) @ rot.T + [0.3, -0.2, 0.5]
    loop = np.arange(len(COMB))
    faces, forced = flatfill.fill_loop(xyz, loop)
    assert forced == 0 and len(faces) == len(loop) - 2
    directed = {(int(f[i]), int(f[(i + 1) % 3])) for f in faces for i in range(3)}
    for i in range(len(loop)):
        assert (int(loop[(i + 1) % len(loop)]), int(loop[i])) in directed
        assert (int(loop[i]), int(loop[(i + 1) % len(loop)])) not in directed
    t = xyz[faces]
    area = 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1).sum()
    assert area == pytest.approx(14.0)


def grid_mesh(n=31):
    t = np.linspace(0.0, 1.0, n)
    x, y = np.meshgrid(t, t, indexing="ij")
    v = np.stack([x.ravel(), y.ravel(), 0.05 * np.sin(3 * x.ravel()) * np.cos(2 * y.ravel())], 1)
    return mesh.Mesh("grid", v.astype(np.float32).astype(np.float64), mesh.grid_faces(n, n))


def test_mesh_cut_of_two_disks_on_a_grid():
    m = grid_mesh(31)
    n = 31
    seeds = [8 * n + 8, 22 * n + 20]
    cut = holes.cut_holes(m, 0.12, seeds)
    mc = meshcut.cut_as_faces(cut)
    # rows remapped: the faces index the input's rows, and name the same points as before
    assert mc.faces.min() == 0 and mc.faces.max() == len(mc.cut.keep) - 1
    kept_faces = m.faces[~np.isin(m.faces, cut.removed).any(axis=1)]
    assert np.array_equal(mc.cut.keep[mc.faces], kept_faces)
    assert np.array_equal(mc.positions, m.vertices[mc.cut.keep].astype(np.float32))
    assert not np.isin(mc.cut.keep, mc.cut.removed).any()
    # one loop per disk, each around its own seed; the square's border is the model's own loop
    assert [len(ls) for ls in mc.hole_loops] == [1, 1]
    assert len(mc.own_loops) == 1 and len(mc.own_loops[0]) == 4 * (n - 1)
    for h, seed in enumerate(seeds):
        ring = mc.positions[mc.hole_loops[h][0]]
        d = np.linalg.norm(ring[:, :2] - m.vertices[seed, :2], axis=1)
        assert 0.1 < d.min() and d.max() < 0.2
    # every cut edge is an edge of one of the two loops, with that loop's hole
    assert len(mc.cut_edge_keys) == sum(len(ls[0]) for ls in mc.hole_loops)
    assert sorted(set(mc.cut_edge_hole.tolist())) == [0, 1]


def test_flat_fill_of_a_cut_closes_it_with_the_mesh_orientation():
    m = grid_mesh(31)
    mc = meshcut.cut_as_faces(holes.cut_holes(m, 0.12, [15 * 31 + 15]))
    new, stats = flatfill.flat_fill(mc.positions, mc.hole_loops[0])
    assert stats == [(len(mc.hole_loops[0][0]) - 2, 0)]
    ms = meshmetrics.mesh_scores(mc.positions, mc.faces, mc.positions, new, np.zeros(len(new), np.int64),
                                 mc.cut_edge_keys, mc.cut_edge_hole, 1)
    assert ms["holes_closed"] == 1 and ms["open_edges_in_cut_holes"] == 0
    assert ms["open_edges_total"] == 4 * 30  # the square's own border only
    assert ms["non_manifold_edges"] == 0 and ms["inconsistent_edges"] == 0
    assert ms["input_kept"]
    # the unfilled cut: every loop edge open, attributed to the hole
    ms0 = meshmetrics.mesh_scores(mc.positions, mc.faces, mc.positions, np.zeros((0, 3), np.int64),
                                  np.zeros(0, np.int64), mc.cut_edge_keys, mc.cut_edge_hole, 1)
    assert ms0["holes_closed"] == 0 and ms0["open_edges_per_hole"] == [len(mc.hole_loops[0][0])]


def test_trace_loops_splits_two_loops_touching_at_a_vertex():
    # two triangles' boundaries sharing vertex 0: 0-1-2 and 0-3-4
    edges = np.array([[0, 1], [1, 2], [2, 0], [0, 3], [3, 4], [4, 0]])
    loops = meshcut.trace_loops(edges)
    assert sorted(sorted(lp.tolist()) for lp in loops) == [[0, 1, 2], [0, 3, 4]]


TETRA_V = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], float)
TETRA_F = np.array([[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]])  # outward, consistent


def test_closed_tetrahedron_and_one_with_a_face_removed():
    assert len(meshmetrics.open_edges(TETRA_F, 4)) == 0
    assert meshmetrics.non_manifold_edges(TETRA_F, 4) == 0
    assert meshmetrics.inconsistent_edges(TETRA_F, 4) == 0
    assert np.allclose(meshmetrics.triangle_angles(TETRA_V, TETRA_F), 60.0)
    holed = TETRA_F[:3]
    assert len(meshmetrics.open_edges(holed, 4)) == 3
    keys = np.sort(meshmetrics.open_edges(holed, 4))
    # as a cut: the missing face's three edges, one hole; unfilled, then filled with that face
    ms = meshmetrics.mesh_scores(TETRA_V, holed, TETRA_V, np.zeros((0, 3), np.int64), np.zeros(0, np.int64),
                                 keys, np.zeros(3, np.int64), 1)
    assert ms["open_edges_in_cut_holes"] == 3 and ms["holes_closed"] == 0
    ms = meshmetrics.mesh_scores(TETRA_V, holed, TETRA_V, TETRA_F[3:], np.zeros(1, np.int64), keys,
                                 np.zeros(3, np.int64), 1)
    assert ms["open_edges_in_cut_holes"] == 0 and ms["holes_closed"] == 1
    assert ms["non_manifold_edges"] == 0 and ms["inconsistent_edges"] == 0 and ms["crossing_faces"] == 0
    assert ms["min_angle"] == pytest.approx(60.0) and ms["median_angle"] == pytest.approx(60.0)
    # the patch face flipped: closed, but its three edges run like their neighbours'
    flipped = TETRA_F[3:, ::-1]
    ms = meshmetrics.mesh_scores(TETRA_V, holed, TETRA_V, flipped, np.zeros(1, np.int64), keys,
                                 np.zeros(3, np.int64), 1)
    assert ms["inconsistent_edges"] == 3
    # a second patch face on the same loop: three edges in three faces
    ms = meshmetrics.mesh_scores(TETRA_V, holed, TETRA_V, np.concatenate([TETRA_F[3:], flipped]),
                                 np.zeros(2, np.int64), keys, np.zeros(3, np.int64), 1)
    assert ms["non_manifold_edges"] == 3 and ms["non_manifold_edges_input"] == 0
    from mendbench.meshrunner import meets_targets

    assert not meets_targets(ms, 1)
    # a defect of the input's own is counted apart and does not fail the fill
    fin_v = np.concatenate([TETRA_V, [[3.0, 0.0, 0.0]]])
    fin = np.concatenate([holed, [[0, 1, 4]]])  # a fin: a third face on edge 0-1
    cut_keys = np.sort(meshmetrics.open_edges(holed, 5))  # the same three edges, keys over 5 rows
    ms = meshmetrics.mesh_scores(fin_v, fin, fin_v, TETRA_F[3:], np.zeros(1, np.int64), cut_keys,
                                 np.zeros(3, np.int64), 1)
    assert ms["non_manifold_edges_input"] == 1 and ms["non_manifold_edges"] == 1
    assert ms["holes_closed"] == 1 and meets_targets(ms, 1)


def test_crossing_triangles():
    a = np.array([[[0, 0, 0], [2, 0, 0], [0, 2, 0]]], float)
    through = np.array([[[0.5, 0.5, -1], [0.5, 0.5, 1], [3, 3, 0.5]]], float)  # an edge pierces a
    above = through + [0, 0, 1.5]
    beside = a + [5, 0, 0]
    touching = np.array([[[2, 0, 0], [3, 0, 1], [3, 0, -1]]], float)  # meets a at a corner only
    assert meshmetrics.triangles_intersect(a, through).tolist() == [True]
    assert meshmetrics.triangles_intersect(through, a).tolist() == [True]
    assert meshmetrics.triangles_intersect(a, above).tolist() == [False]
    assert meshmetrics.triangles_intersect(a, beside).tolist() == [False]
    assert meshmetrics.triangles_intersect(a, touching).tolist() == [False]
    # in a mesh: two crossing triangles are found; a third sharing a corner with the first is not,
    # nor a fourth sharing an edge with it; a fifth sharing a corner and folded through it is
    v = np.concatenate([a[0], through[0], [[3, -1, 0.0], [3, 0, -1.0], [1, 1, 1.0], [0.5, 0.2, -1], [0.5, 0.2, 1]]])
    f = np.array([[0, 1, 2], [3, 4, 5], [1, 6, 7], [0, 2, 8], [1, 9, 10]])
    assert meshmetrics.crossing_faces(v, f, np.arange(5)).tolist() == [True, True, False, False, True]
    assert meshmetrics.crossing_faces(v, f[[0, 2, 3]], np.arange(3)).tolist() == [False, False, False]
    # a cone of float32 coordinates, tilted: faces around the apex share it and cross nothing
    rot = np.linalg.qr(np.random.default_rng(5).normal(size=(3, 3)))[0]
    ang = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    cone = np.concatenate([[[0, 0, 0.3]], np.stack([np.cos(ang), np.sin(ang), 0 * ang], 1)]) @ rot.T + 0.37
    cone = cone.astype(np.float32)
    fan = np.array([[0, 1 + k, 1 + (k + 1) % 16] for k in range(16)])
    assert not meshmetrics.crossing_faces(cone, fan, np.arange(16)).any()


def test_crossing_faces_none_on_a_closed_surface():
    v, f = mesh.icosphere(2)
    assert not meshmetrics.crossing_faces(v, f, np.arange(len(f))).any()
    # a copy of the sphere shrunk a little and shifted sideways cuts through the first
    v2 = np.concatenate([v, 0.9 * v + [0.5, 0, 0]])
    f2 = np.concatenate([f, f + len(v)])
    assert meshmetrics.crossing_faces(v2, f2, np.arange(len(f))).sum() > 10


def test_integrity_counts_moved_rows_and_changed_faces():
    ok = meshmetrics.integrity(TETRA_V, TETRA_F, np.concatenate([TETRA_V, [[0, 0, 0]]]),
                               np.concatenate([TETRA_F, [[0, 1, 4]]]))
    assert ok["input_kept"]
    moved = TETRA_V.copy()
    moved[2, 0] = np.nextafter(np.float32(moved[2, 0]), np.float32(2))
    bad = meshmetrics.integrity(TETRA_V, TETRA_F, moved, TETRA_F[[1, 0, 2, 3]])
    assert bad["moved_vertices"] == 1 and bad["changed_faces"] == 2 and not bad["input_kept"]


def test_sample_triangles_density():
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    f = np.array([[0, 1, 2], [0, 2, 3]])
    p = flatfill.sample_triangles(v, f, 0.02, seed=1)
    assert len(p) == round(1.0 / (0.5 * np.sqrt(3) * 0.02 ** 2))
    assert (p[:, 2] == 0).all() and (p[:, :2] >= 0).all() and (p[:, :2] <= 1).all()


def test_rasteriser_draws_the_nearest_triangle_and_the_back_colour():
    view = render.view_of([0, 0, 0], [0, 0, 1], 1.0)  # looking down -z, from +z
    v = np.array([[-0.8, -0.8, 0], [0.8, -0.8, 0], [0, 0.8, 0],
                  [-0.8, -0.8, 0.5], [0.8, -0.8, 0.5], [0, 0.8, 0.5]], float)
    red, green = [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]
    img = render.rasterise(v, [[0, 1, 2], [3, 4, 5]], np.array([red, green]), view, size=(64, 64))
    centre = img[36, 32]
    assert centre[1] > 100 and centre[0] == 0  # the upper triangle (z = 0.5, nearer) is in front
    assert (img[2, 2] == render.BACKGROUND).all()
    img = render.rasterise(v, [[0, 2, 1]], np.array([red]), view, size=(64, 64))  # seen from behind
    px = img[36, 32].astype(float)
    assert px[2] > px[1] and px[0] < 255 * 0.8  # drawn in BACK (purple), not red


def test_call_target_returns_the_result_or_the_error():
    from mendbench import worker

    ok = worker.call_target("mendbench.flatfill:signed_area_2d", (COMB,))
    assert ok["status"] == "ok" and ok["result"] == pytest.approx(14.0) and ok["wall_s"] >= 0
    bad = worker.call_target("mendbench.flatfill:ear_clip", (None,))
    assert bad["status"] == "error" and "traceback" in bad


def _case(model, group, radius, seed, closed, min_angle, coverage):
    ms = {"holes_closed": closed, "open_edges_in_cut_holes": 1 - closed, "non_manifold_edges": 2,
          "non_manifold_edges_input": 2,
          "inconsistent_edges": 0, "crossing_faces": 0, "patch_faces": 10, "triangles_below_10": 0,
          "input_kept": True, "min_angle": min_angle, "median_angle": 45.0, "other_new_faces": 0}
    from mendbench.meshrunner import meets_targets

    ms["targets_met"] = meets_targets(ms, 1)
    sc = {"coverage": coverage, "mean_error": 0.5, "lowpass_error": 0.4, "relief_distance": 0.3,
          "spectrum_distance": float("nan"), "spacing": 1.0}
    return {"model": model, "group": group, "radius": radius, "holes": 1, "seed": seed,
            "methods": [{"method": "flat", "label": "flat fill", "status": "ok", "mesh": ms, "scores": sc,
                         "wall_s": 0.1}]}


def test_mesh_report_pools_a_model_and_judges_the_targets():
    from mendbench import meshreport

    cases = [_case("bunny", "tuning", 0.05, 1, 1, 30.0, 1.0), _case("bunny", "tuning", 0.05, 2, 1, 8.0, 0.9),
             _case("bunny", "tuning", 0.1, 1, 0, 30.0, 0.97)]
    p = meshreport.pooled(cases, "flat")
    assert p["targets_met"] == 1  # the second misses the smallest angle, the third is left open
    assert p["closed"] == 2 and p["holes"] == 3 and p["open_edges_in_cut_holes"] == 1
    assert p["min_angle"] == 8.0
    assert p["coverage_min"] == pytest.approx(0.95)  # r = 0.05: the mean over its two seeds
    result = {"date": "d", "commit": "c", "host": {"jobs": 1, "cpus": 2}, "wall_s": 60.0, "errors": [],
              "parameters": {"models": ["bunny"], "radii": [0.05, 0.1], "holes": [1], "seeds": [1, 2],
                             "methods": ["flat"]}, "cases": cases}
    text = meshreport.full(result)
    assert "| bunny | flat fill | 1 of 3 | 2 of 3 | 1 | 0 (6) |" in text and "Tuning half, per model" in text
    assert "Check half" not in text
