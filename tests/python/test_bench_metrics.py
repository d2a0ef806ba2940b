"""The completion benchmark's metrics on their own (bench/mendbench): known answers on small
synthetic meshes. Needs numpy + scipy; no Blender, no open3d, no native module."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))
pytest.importorskip("scipy")

from mendbench import holes, mesh, metrics, methods, report, runner, targets  # noqa: E402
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


def test_cut_rim_and_its_coverage_by_loops(plane_cut):
    # the rim of a disc cut from a grid: the kept vertices one edge from the removed ones, a
    # ring at radius 0.15 (kept: edge-path distance >= 0.15, so Euclidean >= 0.15 / 1.083; see
    # the test above) to one edge beyond (the rim rows are input rows)
    (rim,) = runner.cut_rims(plane_cut)
    v = plane_cut.input_positions.astype(np.float64)
    centre = plane_cut.mesh.vertices[centre_vertex(81)]
    r = np.linalg.norm(v[rim, :2] - centre[:2], axis=1)
    assert 0.15 / 1.083 < r.min() and r.max() < 0.15 + 1.5 / 80
    assert 0.8 * 2 * np.pi * 0.15 * 80 < len(rim) < 1.6 * 2 * np.pi * 0.15 * 80
    s = 1 / 80
    whole = [{"kind": "hole", "points": rim}]
    half = [{"kind": "hole", "points": rim[v[rim, 0] < centre[0] - 3 * s]}]
    assert runner.rim_coverage(plane_cut, whole, s) == [1.0]
    assert 0.35 < runner.rim_coverage(plane_cut, half, s)[0] < 0.6
    # borders do not count, and no loop covers nothing
    assert runner.rim_coverage(plane_cut, [{"kind": "border", "points": rim}], s) == [0.0]
    assert runner.rim_coverage(plane_cut, [], s) == [0.0]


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


def _sparse_inside(n=61, coarse=0.155):
    """A unit plane sampled every 1 / (n - 1), but four times sparser (every other row and
    column) within `coarse` of its centre, triangulated (Delaunay): a decimated mesh's flat part."""
    from scipy.spatial import Delaunay  # noqa: PLC0415

    t = np.linspace(0.0, 1.0, n)
    x, y = np.meshgrid(t, t, indexing="ij")
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    inside = np.hypot(x - 0.5, y - 0.5) < coarse
    keep = ~inside | ((i % 2 == 0) & (j % 2 == 0))
    v = np.stack([x[keep], y[keep], np.zeros(keep.sum())], 1).astype(np.float32).astype(np.float64)
    return mesh.Mesh("sparse-inside", v, Delaunay(v[:, :2]).simplices)


def test_local_density_holds_a_patch_to_the_density_around_it(plane_cut):
    # On a regular grid the truth fills its hole at the ring's density: ratio 1 (both counts).
    out, filled = truth_output(plane_cut)
    s = metrics.score(plane_cut, out, filled)
    assert s["density_per_hole"][0] == pytest.approx(1.0)
    assert s["density_local_per_hole"][0] == pytest.approx(1.0, abs=0.05)
    # Where the hole's inside was sampled four times sparser than its surroundings, the removed
    # vertices undercount the patch its area calls for: the truth scores 1 against the removed
    # count but about 1/4 at the ring's density, and a fill at the ring's density about 4 and 1.
    m = _sparse_inside()
    centre = int(np.argmin(np.hypot(m.vertices[:, 0] - 0.5, m.vertices[:, 1] - 0.5)))
    cut = holes.cut_holes(m, 0.15, [centre])
    out, filled = truth_output(cut)
    s = metrics.score(cut, out, filled)
    assert s["density_per_hole"][0] == pytest.approx(1.0)
    assert 0.2 < s["density_local_per_hole"][0] < 0.35
    step = 1.0 / 60
    g = np.arange(0.0, 1.0 + step / 2, step)
    gx, gy = np.meshgrid(g, g, indexing="ij")
    dense = np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], 1)
    dense = dense[np.hypot(dense[:, 0] - 0.5, dense[:, 1] - 0.5) < 0.14].astype(np.float32)
    inp = cut.input_positions
    s = metrics.score(cut, np.concatenate([inp, dense]), np.r_[np.zeros(len(inp)), np.ones(len(dense))])
    assert s["density_per_hole"][0] > 3.0
    assert 0.75 < s["density_local_per_hole"][0] < 1.1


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


def test_a_cut_that_leaves_no_gap_needs_no_fill():
    """A hole under two spacings across leaves no gap wider than the input's own sampling: there
    is nothing to cover (coverage 1 with nothing added, and the case says so); a real hole
    with nothing added scores 0."""
    m = grid(81)
    tiny = holes.cut_holes(m, 1.2 / 80, [centre_vertex(81)])
    assert 1 <= len(tiny.removed) <= 5
    s = _score(tiny, np.zeros((0, 3)))
    assert s["coverage"] == 1.0 and s["gap_per_hole"] == [False]
    real = holes.cut_holes(m, 0.1, [centre_vertex(81)])
    s = _score(real, np.zeros((0, 3)))
    assert s["coverage"] == 0.0 and s["gap_per_hole"] == [True]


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


# ---------------------------------------------------------------------------- local quadrics
def test_quadric_fit_recovers_a_quadric_and_the_relief_of_a_point():
    rng = np.random.default_rng(1)
    xy = rng.uniform(-1, 1, (6000, 2))
    # a tilted plane: exact in any window, so the residual is 0 and a point raised by h along
    # the normal is h above it
    plane = np.column_stack([xy, 0.3 * xy[:, 0] - 0.2 * xy[:, 1]])
    centres = plane[:50]
    up = np.tile([0.0, 0.0, 1.0], (50, 1))
    fits = metrics.fit_quadrics(plane, centres, 0.3, orient=up)
    assert fits.valid.all() and np.nanmax(fits.rms) < 1e-10
    normal = np.array([-0.3, 0.2, 1.0]) / np.linalg.norm([-0.3, 0.2, 1.0])
    np.testing.assert_allclose(fits.axes[:, :, 2], np.tile(normal, (50, 1)), atol=1e-9)  # oriented up
    np.testing.assert_allclose(fits.height(centres + 0.01 * normal), 0.01, atol=1e-10)
    np.testing.assert_allclose(metrics.relief(plane, centres - 0.004 * normal, 0.3, orient=up), -0.004, atol=1e-4)
    # a paraboloid z = a (x^2 + y^2) around its apex: the fit is exact, c0 = c2 = a rho^2
    bowl = np.column_stack([xy, 0.5 * (xy ** 2).sum(1)])
    fit = metrics.fit_quadrics(bowl, np.zeros((1, 3)), 0.3, orient=up[:1])
    # (random points: the window's principal axes tilt by a little, and so does the fit)
    assert fit.rms[0] < 1e-5
    np.testing.assert_allclose(fit.coef[0, [0, 1, 2, 3, 4]], [0.5 * 0.09, 0.0, 0.5 * 0.09, 0.0, 0.0], atol=5e-4)


def test_quadric_fit_is_invalid_with_too_few_points():
    cloud = np.random.default_rng(2).uniform(0, 1, (20, 3))
    fits = metrics.fit_quadrics(cloud, cloud[:3], 0.05)
    assert not fits.valid.any() and np.isnan(fits.rms).all()
    assert np.isnan(fits.height(cloud[:3])).all()


def test_lowpass_error_sees_shape_not_short_relief():
    t = np.linspace(0, 1, 121)
    x, y = np.meshgrid(t, t, indexing="ij")
    truth = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])
    h = 1.0 / 120
    window = 5 * h
    centre = (np.hypot(truth[:, 0] - 0.5, truth[:, 1] - 0.5) < 0.15)
    added = truth[centre]
    # the truth itself: 0; a constant offset d: d deep inside, less where a window takes in the
    # unmoved input next to the rim
    assert metrics.lowpass_error(added, truth, truth, window) < 1e-12
    shifted = added + [0, 0, 0.003]
    out = np.concatenate([truth[~centre], shifted])
    assert 0.9 * 0.003 < metrics.lowpass_error(shifted, out, truth, window) < 0.003
    deep = np.hypot(shifted[:, 0] - 0.5, shifted[:, 1] - 0.5) < 0.15 - window
    assert metrics.lowpass_error(shifted[deep], out, truth, window) == pytest.approx(0.003, rel=1e-9)
    # relief of wavelength 2 spacings (amplitude 0.003): shorter than the window, it cancels
    rippled = added + np.column_stack([np.zeros((len(added), 2)),
                                       0.003 * np.cos(np.pi * added[:, 0] / h) * np.cos(np.pi * added[:, 1] / h)])
    out = np.concatenate([truth[~centre], rippled])
    assert metrics.lowpass_error(rippled, out, truth, window) < 0.15 * 0.003


def test_w1_distance_of_a_smooth_fill_on_gaussian_relief_is_about_0_8():
    rng = np.random.default_rng(4)
    true = rng.normal(0.0, 2.0, 20000)
    assert metrics.w1_distance(true.copy(), true, 1e-9) == 0.0
    # E|X| / sigma = sqrt(2 / pi) = 0.798 for a fill with no relief at all
    assert metrics.w1_distance(np.zeros(5000), true, 1e-9) == pytest.approx(np.sqrt(2 / np.pi), abs=0.02)
    assert metrics.w1_distance(true + 1.0, true, 1e-9) == pytest.approx(0.5, rel=0.02)  # shift / sigma
    assert np.isnan(metrics.w1_distance(np.zeros(3), true, 1e-9))


def test_semivariogram_and_spectrum_distance():
    rng = np.random.default_rng(5)
    t = np.arange(60, dtype=float)
    x, y = np.meshgrid(t, t, indexing="ij")
    pts = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])
    white = rng.normal(0.0, 1.0, len(pts))
    g = metrics.semivariogram(pts, white, 1.0)
    np.testing.assert_allclose(g, 1.0, rtol=0.05)  # white noise: gamma = variance at every lag
    assert metrics.semivariogram(pts, np.full(len(pts), 3.0), 1.0) == [0.0] * 4
    assert metrics.spectrum_distance(g, g, 1e-12) == 0.0
    assert metrics.spectrum_distance([4 * v for v in g], g, 1e-12) == pytest.approx(np.log(4.0))
    # a smooth field (wavelength 30 spacings): gamma grows with the lag, unlike white noise
    smooth = np.sin(2 * np.pi * pts[:, 0] / 30)
    gs = metrics.semivariogram(pts, smooth, 1.0)
    assert gs[3] > 8 * gs[0]


# ---------------------------------------------------------------------------- the new scores
def _score(cut, added, **kw):
    inp = cut.input_positions
    added = np.asarray(added, np.float32)
    return metrics.score(cut, np.concatenate([inp, added]), np.r_[np.zeros(len(inp)), np.ones(len(added))], **kw)


def test_truth_scores_ideal_on_every_phase_free_score(ripple_cut):
    s = _score(ripple_cut, ripple_cut.removed_positions)
    assert s["lowpass_error"] < 1e-12 and s["relief_distance"] == 0.0 and s["spectrum_distance"] == 0.0
    assert s["f_score"] == 1.0 and s["precision"] == 1.0 and s["recall"] == 1.0
    assert s["phantom"] == 0 and s["away"] == 0 and s["beyond_border"] == 0
    assert s["rms_error"] == 0.0 and s["coverage_per_hole"] == [1.0] and s["density_per_hole"] == [1.0]


def test_shuffled_relief_keeps_the_distribution_and_loses_the_phase(ripple_cut):
    cut = ripple_cut
    spacing = metrics.median_spacing(cut.mesh.vertices)
    shuffled = metrics.shuffled_relief(cut.mesh, cut, spacing, seed=1)
    moved = np.linalg.norm(shuffled - cut.removed_positions, axis=1) > 0
    assert moved.sum() > 0.3 * len(shuffled)
    s = _score(cut, shuffled)
    smooth = cut.removed_positions.copy()
    smooth[:, 2] = 0.0
    z = _score(cut, smooth)
    # the right distribution (a smooth fill scores about 0.8), the wrong spectrum (white)
    assert s["relief_distance"] < 0.3 < z["relief_distance"]
    assert s["spectrum_distance"] > 0.2
    # relief of unknown phase: the core's RMS error is about sqrt(2) sigma, sigma the relief's std
    assert s["rms_error_core"] == pytest.approx(np.sqrt(2) * s["relief_true_std"], rel=0.25)
    assert s["lowpass_error"] < 0.25 * s["rms_error_core"]


def test_phantom_points_and_points_beyond_the_border(plane_cut):
    cut = plane_cut
    spacing = metrics.median_spacing(cut.mesh.vertices)
    # on the surface far from the hole: away, not phantom; 3 spacings above it: phantom;
    # in the plane outside the square: beyond the border
    extra = np.array([[0.1, 0.1, 0.0], [0.12, 0.85, 3 * spacing], [1.0 + 2 * spacing, 0.5, 0.0]])
    s = _score(cut, np.concatenate([cut.removed_positions, extra]))
    assert s["away"] == 2 and s["phantom"] == 1 and s["beyond_border"] == 1
    assert s["away_mean_distance"] == pytest.approx(1.5 * spacing, rel=1e-6)
    # a whole surface (Poisson) has none of these
    w = _score(cut, np.concatenate([cut.removed_positions, extra]), whole_surface=True)
    assert w["away"] is None and w["phantom"] is None and w["beyond_border"] is None


def test_f_score_of_half_a_fill(plane_cut):
    cut = plane_cut
    rp = cut.removed_positions
    half = rp[rp[:, 0] < np.median(rp[:, 0])]
    s = _score(cut, half)
    # every added point is exact; about half the removed surface lies within a spacing of one
    assert s["precision"] == 1.0 and 0.5 < s["recall"] < 0.65
    assert s["f_score"] == pytest.approx(2 * s["recall"] / (1 + s["recall"]))


def test_error_by_depth_from_the_rim(plane_cut):
    cut = plane_cut
    spacing = metrics.median_spacing(cut.mesh.vertices)
    inp_tree = metrics.cKDTree(cut.input_positions.astype(float))
    gap, _ = inp_tree.query(cut.removed_positions)
    # the fill sags by its depth: 0.1 spacing per spacing of distance from the input
    sagged = cut.removed_positions - np.column_stack([np.zeros((len(gap), 2)), 0.1 * gap])
    s = _score(cut, sagged)
    by_depth = s["error_by_depth"]
    assert by_depth[0] < by_depth[1] < by_depth[2] < by_depth[3]
    assert by_depth[1] == pytest.approx(0.1 * 3 * spacing, rel=0.25)  # the band 2-4 spacings


def test_depth_profile_of_large_holes(plane_cut):
    # error growing with depth: at half depth (0.375-0.625 of the deepest) the mean of the band,
    # deep (beyond 0.75) the mean beyond; a hole shallower than the limit is left out
    gap = np.arange(1.0, 11.0)
    holes = np.array([0] * 10 + [1] * 3)
    err = np.concatenate([0.1 * gap, [5.0, 5.0, 5.0]])
    gaps = np.concatenate([gap, [1.0, 2.0, 3.0]])
    half, deep, large = metrics.depth_profile(gaps, err, holes, 2, 6.0)
    assert (half, deep, large) == (pytest.approx(0.5), pytest.approx(0.9), 1)
    assert all(np.isnan(v) for v in metrics.depth_profile(gaps, err, holes, 2, 20.0)[:2])
    # on the plane cut (a disc about 9 spacings deep), a fill that sags by a tenth of its depth:
    # over a disc of radius R, depth R - r with r uniform by area, the half-depth band's mean
    # depth is 0.49 R, the deep band's 0.83 R
    spacing = metrics.median_spacing(plane_cut.mesh.vertices)
    depth, _ = metrics.cKDTree(plane_cut.input_positions.astype(float)).query(plane_cut.removed_positions)
    s = _score(plane_cut, plane_cut.removed_positions - np.column_stack([np.zeros((len(depth), 2)), 0.1 * depth]))
    assert s["large_holes"] == 1
    assert s["error_deep"] / s["error_half_depth"] == pytest.approx(0.833 / 0.49, rel=0.1)
    assert s["error_half_depth"] == pytest.approx(0.049 * depth.max(), rel=0.1)
    assert depth.max() > 6 * spacing


def test_the_smooth_patch_holds_its_shape_target():
    def rows(half, deep):
        return {"mend-tr": {}, "mend-smooth": {"error_half_depth": half, "error_deep": deep, "spacing": 0.5},
                "poisson": {"error_half_depth": 0.5, "error_deep": 0.5, "spacing": 0.5}}

    cases = [_case("bunny", 0.1, 1, 1, rows(0.2, 0.3)), _case("bunny", 0.1, 1, 2, rows(0.2, 0.25))]
    v = targets.model_summary(cases, relief=True, sheet=False)
    # pooled: half depth 0.4 S, deep 0.55 S: 1.375x
    assert v["deep_ratio_smooth"] == pytest.approx(0.55 / 0.4) and v["holds_shape"]
    assert v["deep_ratio_poisson"] == pytest.approx(1.0) and v["large_hole_cases"] == 2
    cases.append(_case("bunny", 0.1, 1, 3, rows(0.2, 0.8)))
    assert not targets.model_summary(cases, relief=True, sheet=False)["holds_shape"]


# ---------------------------------------------------------------------------- models
def test_catalogue_has_fixed_halves_and_every_corpus_model():
    names = set(mesh.names())
    corpus = {p.stem for p in mesh.CORPUS.glob("*.obj")} if mesh.CORPUS.exists() else set()
    assert corpus <= names
    assert {"bunny", "cat", "horse", "asteroid"} <= names
    tuning, check = set(mesh.names("tuning")), set(mesh.names("check"))
    assert not tuning & check and len(tuning) == len(check) == 9
    assert any(mesh.MODELS[n].sheet for n in tuning) and any(mesh.MODELS[n].sheet for n in check)
    assert 2 <= sum(mesh.MODELS[n].relief for n in check) == sum(mesh.MODELS[n].relief for n in tuning)


def test_sheet_is_an_open_disc_with_one_border():
    m = mesh.sheet(n=60)
    borders = runner.mesh_border_loops(m)
    assert len(borders) == 1 and len(borders[0]) > 100
    assert np.allclose(np.linalg.norm(m.normals, axis=1), 1.0)


@pytest.mark.skipif(not mesh.CORPUS.exists(), reason="../shared/corpus is not beside the repository")
def test_corpus_model_and_patch():
    knight = mesh.corpus_model("decimated-knight")
    assert len(knight.vertices) == 502 and knight.vertices.max() == 1.0 and knight.vertices.min() == 0.0
    assert runner.mesh_border_loops(knight) == []
    lion = mesh.corpus_model("lion")
    loops = runner.mesh_border_loops(lion)
    assert len(loops) == 1 and len(loops[0]) == 36  # the corpus README: one opening, 36 edges
    patch = mesh.geodesic_patch(knight, 0.4, (0, 0, 1), "knight-patch")
    assert len(runner.mesh_border_loops(patch)) == 1 and len(patch.vertices) < len(knight.vertices)


# ---------------------------------------------------------------------------- targets and report
def _case(model, r, holes, seed, rows, group="tuning"):
    methods_ = []
    for name, sc in rows.items():
        base = {"coverage": 1.0, "mean_error": 1.0, "rms_error": 1.0, "lowpass_error": 1.0, "relief_distance": 1.0,
                "spectrum_distance": 1.0, "detail_ratio": 1.0, "relief_true_std": 0.0, "phantom": 0, "away": 0,
                "beyond_border": 0, "density_per_hole": [1.0], "spacing": 1.0, "mean_error_area": 1.0,
                "max_error": 1.0, "f_score": 1.0, "density_ratio": 1.0, "lost": 0, "moved": 0}
        methods_.append({"method": name, "label": methods.METHODS[name][0], "status": "ok", "wall_s": 1.0,
                         "scores": {**base, **sc}})
    return {"model": model, "group": group, "radius": r, "holes": holes, "seed": seed, "methods": methods_}


def test_targets_pool_over_seeds_and_judge_each_target():
    cases = [
        _case("bunny", 0.1, 1, 1, {"mend-tr": {"coverage": 1.0, "mean_error": 2.0, "lowpass_error": 1.0,
                                               "relief_distance": 0.2, "spectrum_distance": 0.3, "rms_error": 1.0},
                                   "mend-smooth": {"mean_error": 2.0, "lowpass_error": 1.0, "rms_error": 0.9,
                                                   "relief_true_std": 0.5, "relief_distance": 0.8,
                                                   "spectrum_distance": 4.0},
                                   "poisson": {"mean_error": 2.5, "relief_distance": 0.7, "spectrum_distance": 3.0}}),
        _case("bunny", 0.1, 1, 2, {"mend-tr": {"coverage": 0.88, "mean_error": 2.0, "lowpass_error": 1.0,
                                               "relief_distance": 0.2, "spectrum_distance": 0.3, "rms_error": 1.0},
                                   "mend-smooth": {"mean_error": 2.0, "lowpass_error": 1.0, "rms_error": 0.9,
                                                   "relief_true_std": 0.5, "relief_distance": 0.8,
                                                   "spectrum_distance": 4.0},
                                   "poisson": {"mean_error": 2.5, "relief_distance": 0.7, "spectrum_distance": 3.0}}),
    ]
    v = targets.model_summary(cases, relief=True, sheet=False)
    # coverage is the mean over the seeds of a case: 0.94 < 0.95
    assert v["coverage_min"] == pytest.approx(0.94) and not v["filled"]
    assert v["smooth_vs_poisson"] == pytest.approx(0.8) and v["lowpass_vs_smooth"] == pytest.approx(1.0)
    assert v["relief_below_smooth"] and v["relief_below_poisson"] and v["spectrum_below_poisson"]
    # the oracle bound sqrt(0.9^2 + 0.5^2) = 1.03 > TR's RMS 1.0
    assert v["oracle_bound"] == pytest.approx(np.hypot(0.9, 0.5)) and v["rms_below_bound"] and v["detail_ok"]
    # with relief the fill must also be as rough as the truth: detail ratio (geometric mean) 0.8-1.25
    for ratio, ok in ((1.3, False), (1.2, True), (0.75, False)):
        for case in cases:
            case["methods"][0]["scores"]["detail_ratio"] = ratio
        v = targets.model_summary(cases, relief=True, sheet=False)
        assert v["detail_ratio"] == pytest.approx(ratio) and v["detail_ok"] == ok, ratio
    # dense patches: holes over 1.5x the points their area calls for at the density around them
    cases[0]["methods"][0]["scores"]["density_local_per_hole"] = [1.6, 1.0, float("nan")]
    cases[1]["methods"][0]["scores"]["density_local_per_hole"] = [1.5]
    v = targets.model_summary(cases, relief=True, sheet=False)
    assert (v["dense_patches"], v["patches"]) == (1, 3)
    cases[0]["methods"][0]["scores"]["detail_ratio"] = 0.5  # geometric mean sqrt(0.5 * 2) = 1
    cases[1]["methods"][0]["scores"]["detail_ratio"] = 2.0
    assert targets.model_summary(cases, relief=True, sheet=False)["detail_ok"]
    # without relief the detail target is the mean error against the smooth patch's
    v = targets.model_summary(cases, relief=False, sheet=False)
    assert v["error_vs_smooth"] == pytest.approx(1.0) and v["detail_ok"]
    cases[0]["methods"][0]["scores"]["mean_error"] = 2.5  # TR 1.125x smooth's over the two cases
    assert not targets.model_summary(cases, relief=False, sheet=False)["detail_ok"]


def test_half_summary_and_report_tables():
    rows = {"mend-tr": {}, "mend-smooth": {}, "poisson": {"mean_error": 0.5}}
    result = {"date": "d", "commit": "c", "host": {"jobs": 2, "cpus": 2}, "wall_s": 60.0,
              "parameters": {"models": ["bunny", "armadillo"], "radii": [0.1], "holes": [1], "seeds": [1],
                             "methods": list(rows)},
              "cases": [_case("bunny", 0.1, 1, 1, rows), _case("armadillo", 0.1, 1, 1, rows, "check")],
              "openings": [{"model": "lion", "openings": [{"edges": 36, "perimeter": 1.0, "found": [
                  {"kind": "hole", "reason": "closed around", "points": 30}]}], "other_loops": []}],
              "errors": []}
    models = targets.per_model(result)
    h = targets.half_summary(models, "tuning")
    assert h["models"] == 1 and h["smooth_at_most_poisson"] == (0, 1) and h["smooth_worst"] == pytest.approx(2.0)
    text = report.summary(result)
    assert "| filled: coverage >= 0.95 on every case (mean over seeds) | 1 of 1 | 1 of 1 |" in text
    assert "Tuning half, per model" in text and "Check half, per model" in text
    assert "36 edges: hole (closed around, 30 points)" in text
    assert "| bunny | 0.1 | 1 | 1 | Mend TR |" in report.case_table(result)


def test_run_writes_results_and_the_readme_section(tmp_path):
    import update_readme

    res = runner.run(["plane"], [0.05], [1], [1], ["truth", "shuffled", "mend-smooth"], tmp_path / "run", jobs=1,
                     log=lambda *_: None)
    assert not res["errors"], res["errors"]
    case = res["cases"][0]
    rows = {r["method"]: r for r in case["methods"]}
    assert rows["truth"]["scores"]["max_error"] == 0.0 and rows["truth"]["scores"]["relief_distance"] == 0.0
    smooth = rows["mend-smooth"]
    assert smooth["status"] == "ok", smooth.get("message")
    assert smooth["scores"]["coverage"] > 0.95 and smooth["scores"]["lost"] == 0 and smooth["peak_rss_mb"] > 0
    # detection: the cut hole found as a hole and filled; the plane's border found as a border
    assert case["detection"]["cut_holes"][0]["loops"][0]["kind"] == "hole"
    assert case["detection"]["cut_holes"][0]["loops"][0]["filled"]
    assert res["openings"][0]["openings"][0]["found"][0]["kind"] == "border"
    assert (tmp_path / "run" / case["picture"]).read_bytes()[:4] == b"\x89PNG"
    (tmp_path / "run" / "results.md").write_text(report.full(res))
    readme = tmp_path / "README.md"
    readme.write_text("a\n<!-- results:begin -->\nold\n<!-- results:end -->\nb\n")
    update_readme.main(["--json", str(tmp_path / "run" / "results.json"), "--readme", str(readme),
                        "--results", str(tmp_path / "results")])
    text = readme.read_text()
    assert text.startswith("a\n<!-- results:begin -->\n") and text.endswith("<!-- results:end -->\nb\n")
    assert "old" not in text and "Procedural shapes, per model" in text
    assert (tmp_path / "results" / "results.json").exists() and (tmp_path / "results" / case["picture"]).exists()


def test_a_worker_survives_a_method_that_dies(monkeypatch):
    from mendbench import worker

    server = worker.MethodServer()
    try:
        out = server.run("truth", np.zeros((3, 3), np.float32), np.zeros((3, 3), np.float32), None, timeout=60)
        assert out["status"] == "error"  # the oracle needs its data: an error, not a crash
        server._proc.kill()
        server._proc.join()
        out = server.run("truth", np.zeros((3, 3), np.float32), np.zeros((3, 3), np.float32),
                         {"removed_positions": np.ones((2, 3)), "removed_normals": np.ones((2, 3))}, timeout=60)
        assert out["status"] == "ok" and len(out["positions"]) == 5
    finally:
        server.close()


REFERENCE = Path(__file__).resolve().parents[3] / "shared" / "reference" / "holebench.py"


FILL_SCRIPT = """
import sys
from pathlib import Path
import numpy as np
sys.path.insert(0, {bench!r})
import crosscheck
inp, out, model, radius, offset = sys.argv[1:]
p = crosscheck.read_cloud(Path(inp))
cut = crosscheck.recover_cut(crosscheck.reference_mesh(model), p, float(radius))
add = cut.removed_positions - [0.0, 0.0, float(offset)]
head = "ply\\nformat binary_little_endian 1.0\\nelement vertex %d\\n" % (len(p) + len(add))
head += "property float x\\nproperty float y\\nproperty float z\\nend_header\\n"
Path(out).write_bytes(head.encode() + np.vstack([p, add]).astype("<f4").tobytes())
"""


@pytest.mark.skipif(not REFERENCE.exists(), reason="the reference scorer is not beside the repository")
def test_scores_agree_with_the_reference_scorer_on_the_same_cut(tmp_path):
    """The reference cuts a hole in a rippled grid and runs a fill (the removed vertices lowered
    by 0.3 spacings); both scorers score the same two clouds and agree on every score."""
    import crosscheck

    m = rippled(81)
    model = tmp_path / "rippled.obj"
    with open(model, "w") as fh:
        fh.write("".join(f"v {x!r} {y!r} {z!r}\n" for x, y, z in m.vertices.tolist()))
        fh.write("".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in m.faces.tolist()))
    script = tmp_path / "fill.py"
    script.write_text(FILL_SCRIPT.format(bench=str(Path(crosscheck.__file__).parent)))
    spacing = 1.0 / 80
    cmd = f"/usr/bin/python3 {script} {{inp}} {{out}} {model} 0.15 {0.3 * spacing!r}"
    rows = crosscheck.check_file(str(model), 1, 0.15, 1, cmd, work=tmp_path / "work")
    by = {rk: (a, b) for _, _, rk, a, _, b, _, _ in rows}
    for key in ("spacing", "expected", "added", "comp_cov", "acc_max", "acc_mean", "acc_rms", "lowpass_mean",
                "detail_ratio", "elsewhere_off"):
        a, b = by[key]
        assert b == pytest.approx(a, rel=1e-6, abs=1e-9), key
    # the lowered core's relief is the truth's: both near 0 (a few points more in the fill's core,
    # whose relief sign the reference takes from an eigenvector, this benchmark from the normal)
    for key in ("relief_w1", "spectrum_dist"):
        assert max(by[key]) < 0.05, key
    # a vertical offset of 0.3 spacings is at most that far from the rippled surface
    assert by["expected"][0] > 100 and 0.8 * 0.3 * spacing < by["acc_mean"][0] <= 0.3 * spacing
