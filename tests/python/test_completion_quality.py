"""Smooth completion on the completion benchmark's real and procedural surfaces: holes cut out
of the glmark2 bunny (a real scan) and of a rippled torus, filled with mend.fill_holes(detail=False)
and scored against the true mesh (bench/mendbench). Needs scipy and the native module."""

import functools
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))
pytest.importorskip("scipy")

import mend  # noqa: E402
from mendbench import holes, mesh, metrics  # noqa: E402

# (model, radius, holes). Three bunny holes at r = 0.1 put one next to the scan's own
# under-sampled base, where a detection that merges the two loops fills only part of it.
# "demo" is scripts/demo.py's cut (radii 0.1, 0.05, 0.05): its 0.1 hole takes the tip off an
# ear, so the missing surface wraps round a thin part (both sides and the edge between).
CASES = [("bunny", 0.05, 1), ("bunny", 0.1, 1), ("bunny", 0.1, 3), ("torus", 0.1, 1), ("demo", 0.1, 3)]


# Known bugs (checked, then marked xfail only while they still fail). The stray sheets that the
# base-gap fill next to a cut hole grew past the base's crease (11.5 spacings off) are gone
# since resampling drops crossings that hover over existing surface (ResampleOptions::hoverCos).
KNOWN_BUGS = {
    ("bunny", 0.1, 3, "accuracy"): "the loop round a cut hole and the base's own gap spans the base's crease, "
                                   "which the smooth patch rounds (mean 0.51 spacings)",
    ("demo", 0.1, 3, "coverage"): "the cut-off ear tip is closed too short: the finer RBF levels pull the "
                                  "patch's tip back towards the rim (the ear hole's own coverage is 0.71)",
    ("demo", 0.1, 3, "density"): "the ear tip's uncovered part has no points (added / removed 0.77)",
    ("bunny", 0.1, 1, "coverage"): "the polyharmonic spline that carries this hole's shape (its ring lies 1-2 "
                                   "spacings from one quadric) bulges 0.5 spacings outward at depth: coverage "
                                   "0.96 (one quadric: 1.0; over seeds 1-3 the spline covers 0.93, one quadric 0.88)",
}


def _check(scored, check, ok, detail):
    model, radius, count, *_ = scored
    reason = KNOWN_BUGS.get((model, radius, count, check))
    if not ok and reason:
        pytest.xfail(reason)
    assert ok, detail


@pytest.fixture(scope="module", params=CASES, ids=[f"{m}-r{r}-h{h}" for m, r, h in CASES])
def scored(request):
    model, radius, count = request.param
    if model in ("bunny", "demo") and not Path(mesh.BUNNY_OBJ).exists():
        pytest.skip("glmark2-data's bunny is not installed")
    if model == "demo":
        import demo

        cut = demo.demo_cut()
        m = cut.mesh
    else:
        m = mesh.load(model)
        graph = holes.edge_graph(m.vertices, m.faces)
        cut = holes.cut_holes(m, radius, holes.choose_seeds(m, radius, count, 1, graph), graph)
    result = mend.fill_holes(cut.input_positions, cut.input_normals, detail=False)
    dist = metrics.TriangleDistance(m.vertices, m.faces)
    score = metrics.score(cut, result.positions, result.filled, dist=dist)
    added_everywhere = np.asarray(result.positions)[np.asarray(result.filled).astype(bool)]
    return model, radius, count, score, dist(added_everywhere.astype(np.float64))


def test_input_is_kept_bit_for_bit(scored):
    *_, score, _ = scored
    assert score["lost"] == 0 and score["moved"] == 0


def test_fill_covers_the_hole(scored):
    # The bar: an added point within 2 spacings of at least 98% of the missing surface.
    *_, score, _ = scored
    _check(scored, "coverage", score["coverage"] >= 0.98, score["coverage"])


def test_fill_has_the_input_density(scored):
    *_, score, _ = scored
    _check(scored, "density", 0.8 <= score["density_ratio"] <= 1.25, score["density_ratio"])


def test_fill_lies_on_the_true_surface(scored):
    # Mean error below 0.5 spacings: a patch that sags or bulges across the hole (the RBF
    # before tangent terms and the region quadric sagged by 1.15 spacings on the bunny at
    # r = 0.1) fails; the relief the smooth patch cannot know (the bunny's fur, the torus
    # ripple) stays well under it.
    *_, score, _ = scored
    _check(scored, "accuracy", score["mean_error"] < 0.5 * score["spacing"], score["mean_error"] / score["spacing"])


def test_no_stray_points(scored):
    # Points added outside the cut hole fill the scan's own gaps: the bunny's base has patches
    # of 30-45 spacings with no vertex, across the sharp crease between the flat base and the
    # body. A smooth patch rounds that crease (3.7 spacings at most, measured); a stray sheet
    # or a patch on the wrong side of a thin part lies much farther.
    *_, score, errors_everywhere = scored
    _check(scored, "stray", errors_everywhere.max() < 5.0 * score["spacing"], errors_everywhere.max() / score["spacing"])


@functools.lru_cache(maxsize=1)
def _beetle_filled():
    """The beetle with its r = 0.1 seed 1 hole, filled smooth, and its scores."""
    m = mesh.load("beetle")
    graph = holes.edge_graph(m.vertices, m.faces)
    cut = holes.cut_holes(m, 0.1, holes.choose_seeds(m, 0.1, 1, 1, graph), graph)
    result = mend.fill_holes(cut.input_positions, cut.input_normals, detail=False)
    score = metrics.score(cut, result.positions, result.filled, dist=metrics.TriangleDistance(m.vertices, m.faces))
    return result, score


@pytest.mark.skipif(not mesh.CORPUS.exists(), reason="../shared/corpus is not beside the repository")
def test_a_large_hole_off_any_quadric_keeps_its_shape():
    # The beetle's r = 0.1 hole: its ring lies far from one quadric, whose extrapolation left the
    # patch 1.58 spacings off on average (coverage 0.75); the polyharmonic spline that carries
    # such a shape measures 0.24 spacings and covers the hole.
    result, score = _beetle_filled()
    assert score["mean_error"] < 0.5 * score["spacing"], score["mean_error"] / score["spacing"]
    assert score["coverage"] >= 0.95, score["coverage"]
    assert any(hole["shape"] == "spline" for hole in result.holes)


@pytest.mark.skipif(not mesh.CORPUS.exists(), reason="../shared/corpus is not beside the repository")
def test_lids_do_not_spread_over_sparse_surface_beside_them():
    # The beetle's windows are its own openings, which the closure rule lids; the car's body
    # around them is sampled several times more coarsely than their rims. Judged at the rim's
    # spacing, the lids' zero set ran on over the body between its vertices: 592 points added
    # away from the cut hole and the openings' rims, 36 of them more than 2 spacings off the
    # surface. In the input's own spacing there: 1 and 0 (bound: a tenth of before).
    _, score = _beetle_filled()
    assert score["away"] <= 60, score["away"]
    assert score["phantom"] == 0, score["phantom"]


@pytest.mark.parametrize("model, radius, seed", [("lion", 0.05, 2), ("horse", 0.1, 1)])
def test_no_second_layer_over_the_model(model, radius, seed):
    # The patches of the models' own small gaps ran on past their rims along the model a spacing
    # or two off it, which the hover test let through: one lion patch put 9 points more than 2
    # spacings off the surface away from the cut hole, three horse patches 5, 4 and 3. Crossings
    # over sampled surface that face its way are now dropped: at most 1 per patch (counted per
    # patch, so that one more small gap found on the decimated horse does not read as a layer).
    if model == "lion" and not mesh.CORPUS.exists():
        pytest.skip("../shared/corpus is not beside the repository")
    if model == "horse" and not Path(mesh.GLMARK2_MODELS, "horse.3ds").exists():
        pytest.skip("glmark2-data's models are not installed")
    m = mesh.load(model)
    graph = holes.edge_graph(m.vertices, m.faces)
    cut = holes.cut_holes(m, radius, holes.choose_seeds(m, radius, 1, seed, graph), graph)
    result = mend.fill_holes(cut.input_positions, cut.input_normals, detail=False)
    dist = metrics.TriangleDistance(m.vertices, m.faces)
    score = metrics.score(cut, result.positions, result.filled, dist=dist)
    assert score["coverage"] >= 0.95, score["coverage"]
    filled = np.asarray(result.filled).astype(bool)
    per_patch = []
    for hole in result.holes:
        rows = ~filled | (np.asarray(result.hole_id) == hole["id"])
        per_patch.append(metrics.score(cut, result.positions[rows], result.filled[rows], dist=dist)["phantom"])
    if model == "horse" and max(per_patch) > 1:
        pytest.xfail("a sliver of the horse's own sampling (10 rim points 1-3.7 spacings apart), found since rim "
                     "links take the geometric mean of the two spacings, gets a patch whose zero set folds away "
                     "from the model beside it: 9 of its 52 points 2-3.8 spacings off, most with grad f across "
                     "or against the normals of the input below, the rest over a gap of it, so that neither the "
                     "hover nor the layer test drops them")
    assert max(per_patch) <= 1, per_patch
