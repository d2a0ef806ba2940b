"""The completion benchmark's metrics on their own (bench/mendbench): known answers on small
synthetic meshes. Needs numpy + scipy; no Blender, no open3d, no native module."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))
pytest.importorskip("scipy")

from mendbench import holes, mesh, metrics, methods  # noqa: E402
from mendbench.render import palette, sheet, splat, view_of, write_png  # noqa: E402


def grid(n=81, z=None):
    """Unit square grid mesh, z(x, y) optional."""
    t = np.linspace(0.0, 1.0, n)
    x, y = np.meshgrid(t, t, indexing="ij")
    h = np.zeros_like(x) if z is None else z(x, y)
    v = np.stack([x.ravel(), y.ravel(), h.ravel()], 1)
    # float32-exact vertices, like the benchmark's meshes (mesh.to_unit_box): the input cloud
    # is float32, so the true mesh must hold the same values
    v = v.astype(np.float32).astype(np.float64)
    return mesh.Mesh("grid", v, mesh.grid_faces(n, n))


RIPPLE_W, RIPPLE_A = 0.1, 0.01


def rippled(n=81):
    return grid(n, lambda x, y: RIPPLE_A * np.sin(2 * np.pi * x / RIPPLE_W)
                * np.sin(2 * np.pi * y / RIPPLE_W))


def centre_vertex(n):
    return (n // 2) * n + n // 2


@pytest.fixture(scope="module")
def plane_cut():
    m = grid(81)
    return holes.cut_holes(m, 0.15, [centre_vertex(81)])


@pytest.fixture(scope="module")
def ripple_cut():
    m = rippled(81)
    return holes.cut_holes(m, 0.2, [centre_vertex(81)])


def truth_output(cut):
    out, _, filled, _, _ = methods.run("truth", cut.input_positions, cut.input_normals,
                                    {"removed_positions": cut.removed_positions,
                                     "removed_normals": cut.removed_normals})
    return out, filled


# ---------------------------------------------------------------------------- distances
def test_point_triangle_distance_regions():
    a, b, c = np.array([0.0, 0, 0]), np.array([1.0, 0, 0]), np.array([0.0, 1, 0])
    p = np.array([[0.2, 0.2, 0.5],     # face: height
                  [-1.0, -1.0, 0.0],   # vertex a
                  [2.0, 0.0, 0.0],     # vertex b
                  [0.5, -0.3, 0.4],    # edge ab
                  [1.0, 1.0, 0.0]])    # edge bc
    rep = lambda x: np.repeat(x[None], len(p), 0)  # noqa: E731
    cp = metrics.closest_points_on_triangles(p, rep(a), rep(b), rep(c))
    d = np.linalg.norm(p - cp, axis=1)
    np.testing.assert_allclose(d, [0.5, 2 ** 0.5, 1.0, 0.5, 0.5 * 2 ** 0.5], atol=1e-12)


def test_triangle_distance_is_exact_against_brute_force():
    m = mesh.sphere_bumps(level=3, n_bumps=10)
    rng = np.random.default_rng(3)
    q = rng.uniform(-0.1, 1.1, size=(300, 3))
    d = metrics.TriangleDistance(m.vertices, m.faces)(q)
    tri = m.vertices[m.faces]
    brute = np.array([np.linalg.norm(
        p - metrics.closest_points_on_triangles(np.repeat(p[None], len(tri), 0), tri[:, 0],
                                                tri[:, 1], tri[:, 2]), axis=1).min() for p in q])
    np.testing.assert_allclose(d, brute, rtol=0, atol=1e-12)


# ---------------------------------------------------------------------------- cutting
def test_geodesic_cut_on_a_plane_is_a_disc(plane_cut):
    v = plane_cut.mesh.vertices
    centre = v[centre_vertex(81)]
    r_xy = np.linalg.norm(v[:, :2] - centre[:2], axis=1)
    removed = np.zeros(len(v), bool)
    removed[plane_cut.removed] = True
    # the edge-path distance is >= the Euclidean one, and at most 1.083x it on this
    # triangulation (axis and diagonal edges: worst 1/cos(22.5 deg) = 1.082), so
    # every removed vertex is inside the disc and every vertex within r/1.083 is removed
    assert np.all(r_xy[removed] < 0.15 + 1e-12)
    assert np.all(removed[r_xy < 0.15 / 1.083])
    spacing = 1 / 80
    disc = np.pi * 0.15 ** 2 / spacing ** 2
    assert 0.8 * disc < removed.sum() <= disc * 1.05
    assert len(plane_cut.keep) + len(plane_cut.removed) == len(v)
    assert np.all(plane_cut.hole_of_removed == 0)


def test_seeds_avoid_border_and_each_other():
    m = grid(101)
    g = holes.edge_graph(m.vertices, m.faces)
    seeds = holes.choose_seeds(m, 0.1, 3, seed=5, graph=g)
    assert len(set(seeds.tolist())) == 3
    c = m.vertices[seeds, :2]
    assert np.all((c >= 0.2 - 1e-9) & (c <= 0.8 + 1e-9))  # >= 2r from the border
    dd = np.linalg.norm(c[:, None] - c[None], axis=2)
    assert dd[np.triu_indices(3, 1)].min() >= 0.3 / 1.083 - 1e-9
    cut = holes.cut_holes(m, 0.1, seeds, g)
    assert sorted(np.unique(cut.hole_of_removed).tolist()) == [0, 1, 2]


# ---------------------------------------------------------------------------- scores
def test_truth_scores_zero_error_full_coverage_detail_one(ripple_cut):
    out, filled = truth_output(ripple_cut)
    s = metrics.score(ripple_cut, out, filled)
    # the truth is the mesh's own vertices (float32-rounded, see to_unit_box / Cut): the
    # closest-point routine returns a vertex itself in its vertex region, so exactly 0
    assert s["max_error"] == 0.0 and s["mean_error"] == 0.0
    assert s["coverage"] == 1.0 and s["density_ratio"] == 1.0
    # the same point set in another order: equal up to float rounding of the fits
    assert s["detail_ratio"] == pytest.approx(1.0, abs=1e-9)
    assert s["lost"] == 0 and s["moved"] == 0
    assert s["added"] == len(ripple_cut.removed) and s["added_outside_cut_holes"] == 0


def test_plane_fill_on_plane_scores_zero(plane_cut):
    rng = np.random.default_rng(0)
    # an independent fill: random points of the plane z = 0 inside the hole
    centre = plane_cut.mesh.vertices[centre_vertex(81)]
    ang, rad = rng.uniform(0, 2 * np.pi, 800), 0.13 * np.sqrt(rng.uniform(0, 1, 800))
    fill = np.stack([centre[0] + rad * np.cos(ang), centre[1] + rad * np.sin(ang),
                     np.zeros(800)], 1).astype(np.float32)
    inp = plane_cut.input_positions
    out = np.concatenate([inp, fill])
    filled = np.r_[np.zeros(len(inp)), np.ones(len(fill))]
    s = metrics.score(plane_cut, out, filled)
    assert s["max_error"] == 0.0 and s["added"] == 800
    assert s["detail_ratio"] != s["detail_ratio"] or s["roughness_added"] < 1e-12


@pytest.mark.parametrize("offset", [0.002, -0.005])
def test_offset_along_normal_scores_the_offset(ripple_cut, offset):
    cut = ripple_cut
    moved = (cut.removed_positions + offset * cut.removed_normals).astype(np.float32)
    inp = cut.input_positions
    out = np.concatenate([inp, moved])
    s = metrics.score(cut, out, np.r_[np.zeros(len(inp)), np.ones(len(moved))])
    # on a curved surface a point moved by h along a vertex normal is at distance h from the
    # tangent plane and within O(h^2 * curvature) of h from the surface (curvature here at most
    # a*(2 pi/w)^2 ~ 40, so h^2*k ~ 1e-3 * |h|); float32 rounding adds ~1e-8
    assert s["max_error"] == pytest.approx(abs(offset), rel=0.02)
    assert s["mean_error"] == pytest.approx(abs(offset), rel=0.02)


def test_area_mean_does_not_follow_where_the_points_crowd(plane_cut):
    """A fill 0.002 off the plane in its left half and 0.006 off in its right half: by area
    the mean is 0.004 whether the left half has 1x or 4x the points (by point it is 0.004 and
    0.0028)."""
    cut = plane_cut
    inp = cut.input_positions
    centre = cut.removed_positions.mean(axis=0)
    radius = np.linalg.norm(cut.removed_positions - centre, axis=1).max()
    rng = np.random.default_rng(3)

    def fill(left_factor):
        step = 0.0125  # the grid's spacing: fills as dense as the input, and 2x finer on the left
        x, y = np.meshgrid(np.arange(-radius, radius, step), np.arange(-radius, radius, step))
        base = np.stack([x.ravel(), y.ravel()], 1) + rng.uniform(-0.2, 0.2, (x.size, 2)) * step
        fine = step / np.sqrt(left_factor)
        x, y = np.meshgrid(np.arange(-radius, 0, fine), np.arange(-radius, radius, fine))
        left = np.stack([x.ravel(), y.ravel()], 1) + rng.uniform(-0.2, 0.2, (x.size, 2)) * fine
        xy = np.concatenate([left, base[base[:, 0] >= 0]]) if left_factor > 1 else base
        xy = xy[np.linalg.norm(xy, axis=1) < radius] + centre[:2]
        z = np.where(xy[:, 0] < centre[0], 0.002, 0.006)
        return np.column_stack([xy, z]).astype(np.float32)

    for left_factor, by_point in ((1, 0.004), (4, 0.0028)):
        added = fill(left_factor)
        out = np.concatenate([inp, added])
        s = metrics.score(cut, out, np.r_[np.zeros(len(inp)), np.ones(len(added))])
        assert s["mean_error"] == pytest.approx(by_point, rel=0.1)
        # the rim's half-disc neighbourhoods and the jitter leave a few percent either way
        assert s["mean_error_area"] == pytest.approx(0.004, rel=0.06)


def test_smooth_fill_of_rippled_surface_has_low_detail_ratio(ripple_cut):
    cut = ripple_cut
    rp = cut.removed_positions
    smooth = rp.copy()
    smooth[:, 2] = 0.0  # the mean surface, ripples gone
    inp = cut.input_positions
    out = np.concatenate([inp, smooth.astype(np.float32)])
    s = metrics.score(cut, out, np.r_[np.zeros(len(inp)), np.ones(len(smooth))])
    assert s["detail_ratio"] < 0.3
    assert s["coverage"] > 0.99
    assert s["max_error"] == pytest.approx(RIPPLE_A, rel=0.1)


def test_coverage_and_density_of_half_a_fill(plane_cut):
    rp = plane_cut.removed_positions
    half = rp[rp[:, 0] < plane_cut.mesh.vertices[centre_vertex(81), 0]]
    # a removed vertex counts when an added point is within the radius: with a radius below the
    # spacing only the half itself, with 2 spacings also a band of 2 spacings past its edge
    assert metrics.coverage(rp, half, 1e-9) == len(half) / len(rp)
    band = metrics.coverage(rp, half, 2 / 80)
    assert len(half) / len(rp) < band < len(half) / len(rp) + 2 * (2 / 80) * 0.3 / (np.pi * 0.15 ** 2)
    assert metrics.coverage(rp, np.zeros((0, 3)), 1.0) == 0.0


def test_points_outside_the_cut_holes_are_not_scored(plane_cut):
    inp = plane_cut.input_positions
    far = np.array([[0.05, 0.05, 0.3]], np.float32)  # above an input region
    out = np.concatenate([inp, plane_cut.removed_positions.astype(np.float32), far])
    s = metrics.score(plane_cut, out, np.r_[np.zeros(len(inp)), np.ones(len(out) - len(inp))])
    assert s["added_outside_cut_holes"] == 1 and s["max_error"] == 0.0


def test_input_integrity_counts_lost_and_moved():
    inp = np.arange(30, dtype=np.float32).reshape(10, 3)
    assert metrics.input_integrity(inp, inp.copy()) == (0, 0)
    out = inp.copy()
    out[3, 1] = np.nextafter(out[3, 1], np.float32(1e9))  # one ulp is a move
    out[7] = np.nan
    assert metrics.input_integrity(inp, out) == (0, 2)
    assert metrics.input_integrity(inp, inp[:6]) == (4, 0)
    assert metrics.input_integrity(inp, np.concatenate([inp, inp])) == (0, 0)
    assert metrics.input_integrity(inp, inp.astype(np.float64)) == (0, 0)


# ---------------------------------------------------------------------------- files
def test_obj_reader_and_normals(tmp_path):
    p = tmp_path / "quad.obj"
    p.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1/1/1 2/2/2 3/3/3 4/4/4\n")
    v, f = mesh.read_obj(str(p))
    assert v.shape == (4, 3) and f.tolist() == [[0, 1, 2], [0, 2, 3]]
    np.testing.assert_allclose(mesh.vertex_normals(v, f), [[0, 0, 1]] * 4)
    assert mesh.boundary_vertices(f, 4).all()
    u = mesh.to_unit_box(v * 3 + 5)
    assert u.min() == 0 and u.max() == 1


def test_3ds_reader_and_weld(tmp_path):
    """A hand-built 3DS file: a square as two triangles, one corner stored twice (a seam)."""
    import struct

    verts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [1, 1, 0]], np.float32)
    tris = np.array([[0, 1, 2, 0], [0, 4, 3, 0]], np.uint16)  # the 4th value is a flag word

    def chunk(cid, body):
        return struct.pack("<HI", cid, 6 + len(body)) + body

    mesh_body = chunk(0x4110, struct.pack("<H", len(verts)) + verts.tobytes()) + \
        chunk(0x4120, struct.pack("<H", len(tris)) + tris.tobytes())
    data = chunk(0x4D4D, chunk(0x3D3D, chunk(0x4000, b"square\0" + chunk(0x4100, mesh_body))))
    path = tmp_path / "square.3ds"
    path.write_bytes(data)
    v, f = mesh.read_3ds(str(path))
    assert v.shape == (5, 3) and f.tolist() == [[0, 1, 2], [0, 4, 3]]
    v, f = mesh.weld(v, f)
    assert len(v) == 4 and len(f) == 2
    assert np.allclose(v[f].sum(axis=1)[:, 2], 0)
    assert len(np.unique(f)) == 4  # both triangles share the welded corner


def test_picture_is_a_png(tmp_path):
    m = grid(21)
    view = view_of(m.vertices.mean(0), [0, 0, 1], 0.6)
    img = splat(m.vertices, m.normals, palette(m.vertices[:, 0]), view, (64, 48), 2)
    assert img.shape == (48, 64, 3) and (img != 250).any()
    write_png(tmp_path / "a.png", sheet([[img, img]]))
    assert (tmp_path / "a.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# ---------------------------------------------------------------------------- phase oracle
def test_phase_oracle_sphere_centre_is_found_under_relief():
    import phase_oracle

    rng = np.random.default_rng(3)
    d = rng.normal(size=(4000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    centre = np.array([0.5, 0.4, 0.6])
    # +-3% radial relief: the centre must come out within a tenth of it
    pts = centre + d * (0.3 + 0.009 * rng.uniform(-1.0, 1.0, (len(d), 1)))
    assert np.linalg.norm(phase_oracle.sphere_centre(pts) - centre) < 9e-4


def test_phase_oracle_copies_the_true_relief_elsewhere():
    import phase_oracle

    m = rippled(101)
    m.name = "plane"
    field = phase_oracle.HeightField(m)
    at = m.vertices[[0, 5050, 10200], :2]
    assert np.allclose(field.sample(at), m.vertices[[0, 5050, 10200], 2], atol=1e-9)
    cut = holes.cut_holes(m, 0.1, [centre_vertex(101)])
    q, up = field.coordinates(cut.removed_positions)
    assert np.allclose(up, [0.0, 0.0, 1.0])
    rng = np.random.default_rng(0)
    for _ in range(5):
        moved = field.random_copy(q, 0.1, rng)
        shift = moved.mean(axis=0) - q.mean(axis=0)
        assert np.linalg.norm(shift) > 0.4 and np.all((moved.mean(axis=0) > 0.15) & (moved.mean(axis=0) < 0.85))
        relief = field.sample(moved)
        u, v = field.tangent_uv(q)
        relief -= phase_oracle.quadric_part(u, v, relief)
        # the ripple's own RMS (A / 2 for sin x sin), whatever the phase: a hole of 2 wavelengths
        # across holds it to within 15%
        assert 0.85 * RIPPLE_A / 2 < np.sqrt(np.mean(relief ** 2)) < 1.15 * RIPPLE_A / 2


# ---------------------------------------------------------------------------- across seeds
def _run(seed, detail, tr_area, poisson_area=2.0, coverage=1.0):
    def row(method, label, **scores):
        return {"method": method, "label": label, "status": "ok", "scores": scores}

    case = {"model": "plane", "radius": 0.05, "holes": 1, "methods": [
        row("truth", "truth", detail_ratio=1.0, coverage=1.0, mean_error_area=0.0),
        row("mend-tr", "Mend TR", detail_ratio=detail, coverage=coverage, mean_error_area=tr_area),
        row("poisson", "Poisson", detail_ratio=0.3, coverage=1.0, mean_error_area=poisson_area)]}
    return {"parameters": {"seed": seed}, "cases": [case]}


def test_across_seeds_judges_a_case_by_its_geometric_mean():
    import across_seeds

    # 1.75 and 0.6 are both out of range on their own; their geometric mean 1.02 is in
    runs = [_run(1, 1.75, 1.0), _run(2, 0.6, 4.0, coverage=0.9)]
    (cases,) = across_seeds.collect(runs).values()
    entry = cases[("plane", 0.05, 1)]
    assert entry["seeds"] == [1, 2] and entry["detail"] == [1.75, 0.6]
    text = across_seeds.report(runs)
    assert "| plane | 0.05 | 1 | 1.75, 0.60 | 1.02 | 1.00x | 0.900 |" in text
    assert "detail in 0.8-1.25 on 1 of 1 cases by their mean over the seeds (0 of 2 single runs)" in text
    # a method missing from a run counts only where it ran
    runs[1]["cases"][0]["methods"][1]["status"] = "failed"
    assert "(seeds 1)" in across_seeds.report(runs)


def _model_case(model, tr, smooth, poisson, detail, radius=0.05):
    """One case: (mean error by point, by area) of TR, smooth and Poisson, and TR's detail."""
    def row(method, label, errors, ratio):
        scores = {"mean_error": errors[0], "mean_error_area": errors[1], "detail_ratio": ratio,
                  "max_error": 2 * errors[0], "coverage": 1.0, "density_ratio": 1.0, "added_outside_cut_holes": 0,
                  "added_non_finite": 0, "lost": 0, "moved": 0}
        return {"method": method, "label": label, "status": "ok", "scores": scores, "wall_s": 0.1, "peak_rss_mb": 1.0}

    return {"model": model, "radius": radius, "holes": 1, "methods": [
        row("truth", "truth", (0.0, 0.0), 1.0), row("mend-smooth", "Mend smooth", smooth, 0.4),
        row("mend-tr", "Mend TR", tr, detail), row("poisson", "Poisson", poisson, 0.3)]}


def test_targets_are_judged_per_model_over_its_cases():
    from mendbench import targets

    runs = [{"cases": [
        # plane: TR worse than smooth on one case and better on the other; pooled it is better
        # (2 + 4 = 6 against 3 + 3.5), and better than Poisson by area only
        _model_case("plane", (2.0, 2.0), (3.0, 3.0), (2.0, 3.0), 0.64),
        _model_case("plane", (4.0, 4.0), (3.5, 3.5), (3.5, 3.5), 1.5, radius=0.1),
    ]}, {"cases": [
        # a second run of the sphere: pooled with the first run's cases of the same model
        _model_case("sphere", (1.0, 1.0), (1.5, 1.5), (1.2, 1.2), 0.9),
    ]}, {"cases": [
        _model_case("sphere", (1.0, 1.0), (1.5, 1.5), (1.2, 1.2), 1.1),
        # no Poisson: not compared, so it does not count
        {"model": "sphere", "radius": 0.1, "holes": 3, "methods": [
            {"method": "mend-tr", "label": "Mend TR", "status": "ok",
             "scores": {"mean_error": 9.0, "mean_error_area": 9.0, "detail_ratio": 5.0}},
            {"method": "mend-smooth", "label": "Mend smooth", "status": "ok",
             "scores": {"mean_error": 1.0, "mean_error_area": 1.0, "detail_ratio": 0.4}}]},
    ]}]
    models = targets.per_model(runs)
    assert set(models) == {("Mend TR", "plane"), ("Mend TR", "sphere")}
    plane, sphere = models[("Mend TR", "plane")], models[("Mend TR", "sphere")]
    assert plane["runs"] == 2 and sphere["runs"] == 2
    assert plane["detail"] == pytest.approx(math.sqrt(0.64 * 1.5))  # 0.98: in range
    assert plane["point"] == pytest.approx((3.0, 3.25, 2.75)) and plane["area"] == pytest.approx((3.0, 3.25, 3.25))
    assert not targets.met(plane) and targets.met(plane, "area")  # Poisson is better by point
    assert sphere["detail"] == pytest.approx(math.sqrt(0.99)) and targets.met(sphere)
    text = targets.table(runs)
    assert "| Mend TR | plane | 2 | 0.98 | 0.92x, 0.92x | 1.09x, 0.92x | no, yes |" in text
    assert "| Mend TR | sphere | 2 | 0.99 | 0.67x, 0.67x | 0.83x, 0.83x | yes, yes |" in text
    # a detail ratio out of range fails the model whatever its error
    runs[0]["cases"][1]["methods"][2]["scores"]["detail_ratio"] = 3.0  # sqrt(0.64 * 3) = 1.39
    assert not targets.met(targets.per_model(runs)[("Mend TR", "plane")], "area")
    assert targets.table([{"cases": []}]) == ""


def test_readme_section_and_across_seeds_show_the_targets_per_model(tmp_path):
    import across_seeds
    import update_readme

    run = {"date": "2026-12-14T00:00:00", "commit": "abc", "host": {"cpus": 2}, "wall_s": 1.0,
           "parameters": {"models": ["plane"], "radii": [0.05], "holes": [1], "seed": 1},
           "cases": [_model_case("plane", (2.0, 2.0), (3.0, 3.0), (2.5, 2.5), 1.0)]}
    row = "| Mend TR | plane | 1 | 1.00 | 0.67x, 0.67x | 0.80x, 0.80x | yes, yes |"
    text = update_readme.section(run, tmp_path / "results.json", None, tmp_path)
    assert update_readme.TARGETS_NOTE in text and row in text
    report = across_seeds.report([run, dict(run, parameters={"seed": 2})])
    assert "### Targets per model, over all the runs" in report
    assert "| Mend TR | plane | 2 | 1.00 | 0.67x, 0.67x | 0.80x, 0.80x | yes, yes |" in report


# ---------------------------------------------------------------------------- end to end
def test_run_writes_json_markdown_picture_and_readme_section(tmp_path):
    import json

    from mendbench import runner

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))
    import update_readme

    res = runner.run(["plane"], [0.05], [1], ["truth"], tmp_path / "run", log=lambda *a: None)
    data = json.loads((tmp_path / "run" / "results.json").read_text())
    (row,) = data["cases"][0]["methods"]
    assert row["status"] == "ok" and row["scores"]["max_error"] == 0.0
    assert row["scores"]["coverage"] == 1.0 and row["scores"]["lost"] == 0
    assert "| plane | 0.05 | 1 | truth" in (tmp_path / "run" / "results.md").read_text()
    assert (tmp_path / "run" / data["cases"][0]["picture"]).read_bytes()[:4] == b"\x89PNG"
    readme = tmp_path / "README.md"
    readme.write_text("a\n<!-- results:begin -->\nold\n<!-- results:end -->\nb\n")
    update_readme.main(["--json", str(tmp_path / "run" / "results.json"), "--readme", str(readme),
                        "--pictures", str(tmp_path / "pics")])
    text = readme.read_text()
    assert text.startswith("a\n<!-- results:begin -->\n") and text.endswith("<!-- results:end -->\nb\n")
    assert "old" not in text and "| plane | 0.05 | 1 | truth" in text
    assert "(pics/plane_r0.05_h1.png)" in text and (tmp_path / "pics" / "plane_r0.05_h1.png").exists()
    assert res["cases"][0]["removed"] > 0


def test_run_reports_time_per_stage_and_iterations(tmp_path):
    # The detail fills' stage times (Mend's own, summed over holes where marked) and the texture
    # optimization's iterations per hole, in results.json, results.md and the README section.
    import json

    from mendbench import runner

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))
    import update_readme

    runner.run(["plane"], [0.05], [1], ["mend-smooth", "mend-tr"], tmp_path / "run", pictures=False,
               log=lambda *a: None)
    data = json.loads((tmp_path / "run" / "results.json").read_text())
    rows = {row["method"]: row for row in data["cases"][0]["methods"]}
    assert rows["mend-tr"]["status"] == "ok", rows["mend-tr"].get("message")
    iterations = rows["mend-tr"]["stats"]["iterations"]
    assert len(iterations) >= 1 and all(i >= 1 for i in iterations)
    assert rows["mend-smooth"]["stats"]["iterations"] == []
    timings = rows["mend-tr"]["timings"]
    assert timings["detail synthesis"] > 0 and timings["detail optimisation (sum over holes)"] > 0
    table = runner.stage_table(data)
    header, rule, *lines = table.strip().split("\n")
    assert "detail optimisation*" in header and header.endswith("| total (s) | iterations per hole |")
    assert len(lines) == 1 and lines[0].startswith("| plane | 0.05 | 1 | Mend TR |")  # smooth has no detail stage
    assert lines[0].split("|")[-2].strip() == runner._iterations_cell({"iterations": iterations})
    assert table in (tmp_path / "run" / "results.md").read_text()
    readme = tmp_path / "README.md"
    readme.write_text("<!-- results:begin -->\n<!-- results:end -->\n")
    update_readme.main(["--json", str(tmp_path / "run" / "results.json"), "--readme", str(readme),
                        "--pictures", str(tmp_path / "pics")])
    assert runner.STAGE_NOTE in readme.read_text() and table in readme.read_text()


def test_iterations_cell():
    from mendbench import runner

    assert runner._iterations_cell({"iterations": [3, 7, 5]}) == "3-7 (mean 5.0)"
    assert runner._iterations_cell({"iterations": [4]}) == "4"
    assert runner._iterations_cell({"iterations": []}) == "-" and runner._iterations_cell({}) == "-"
