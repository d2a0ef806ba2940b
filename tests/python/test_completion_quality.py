"""Smooth completion on the completion benchmark's real and procedural surfaces: holes cut out
of the glmark2 bunny (a real scan) and of a rippled torus, filled with mend.fill_holes(detail=False)
and scored against the true mesh (bench/mendbench). Needs scipy and the native module."""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))
pytest.importorskip("scipy")

import mend  # noqa: E402
from mendbench import holes, mesh, metrics  # noqa: E402

CASES = [("bunny", 0.05), ("bunny", 0.1), ("torus", 0.1)]


@pytest.fixture(scope="module", params=CASES, ids=[f"{m}-r{r}" for m, r in CASES])
def scored(request):
    model, radius = request.param
    if model == "bunny" and not Path(mesh.BUNNY_OBJ).exists():
        pytest.skip("glmark2-data's bunny is not installed")
    m = mesh.load(model)
    graph = holes.edge_graph(m.vertices, m.faces)
    cut = holes.cut_holes(m, radius, holes.choose_seeds(m, radius, 1, 1, graph), graph)
    result = mend.fill_holes(cut.input_positions, cut.input_normals, detail=False)
    dist = metrics.TriangleDistance(m.vertices, m.faces)
    score = metrics.score(cut, result.positions, result.filled, dist=dist)
    added_everywhere = np.asarray(result.positions)[np.asarray(result.filled).astype(bool)]
    return model, radius, score, dist(added_everywhere.astype(np.float64))


def test_input_is_kept_bit_for_bit(scored):
    _, _, score, _ = scored
    assert score["lost"] == 0 and score["moved"] == 0


def test_fill_covers_the_hole(scored):
    # The bar: an added point within 2 spacings of at least 98% of the missing surface.
    _, _, score, _ = scored
    assert score["coverage"] >= 0.98, score["coverage"]


def test_fill_has_the_input_density(scored):
    _, _, score, _ = scored
    assert 0.8 <= score["density_ratio"] <= 1.25, score["density_ratio"]


def test_fill_lies_on_the_true_surface(scored):
    # Mean error below 0.5 spacings: a patch that sags or bulges across the hole (the RBF
    # before tangent terms and the region quadric sagged by 1.15 spacings on the bunny at
    # r = 0.1) fails; the relief the smooth patch cannot know (the bunny's fur, the torus
    # ripple) stays well under it.
    model, radius, score, _ = scored
    assert score["mean_error"] < 0.5 * score["spacing"], (model, radius, score["mean_error"] / score["spacing"])


def test_no_stray_points(scored):
    # Points added outside the cut hole fill the scan's own gaps: the bunny's base has patches
    # of 30-45 spacings with no vertex, across the sharp crease between the flat base and the
    # body. A smooth patch rounds that crease (3.7 spacings at most, measured); a stray sheet
    # or a patch on the wrong side of a thin part lies much farther.
    _, _, score, errors_everywhere = scored
    assert errors_everywhere.max() < 5.0 * score["spacing"], errors_everywhere.max() / score["spacing"]
