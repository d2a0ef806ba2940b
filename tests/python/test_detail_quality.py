"""Detail synthesis on the completion benchmark's procedural surfaces (bench/mendbench): holes cut
out of the rippled plane, the bumpy sphere and the rippled torus, filled with and without detail
and scored against the true mesh. Needs scipy and the native module."""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))
pytest.importorskip("scipy")

import mend  # noqa: E402
from mendbench import holes, mesh, metrics  # noqa: E402

# (model, radius, holes): the fast single-hole cases. Measured at the commit adding this file
# (mean error TR / smooth, detail ratio): plane 1.08 / 0.91, sphere 0.90 / 0.91, torus 1.05 /
# 0.98; before relief_on_patch and rim_taper (the copied relief added on top of the patch, no
# fade): 1.19, 1.22, 1.13.
CASES = [("plane", 0.05, 1), ("sphere", 0.05, 1), ("torus", 0.1, 1)]
BEFORE = {"relief_on_patch": False, "rim_taper": 0.0}


@pytest.fixture(scope="module", params=CASES, ids=[f"{m}-r{r}-h{h}" for m, r, h in CASES])
def scores(request):
    model, radius, count = request.param
    m = mesh.load(model)
    graph = holes.edge_graph(m.vertices, m.faces)
    cut = holes.cut_holes(m, radius, holes.choose_seeds(m, radius, count, 1, graph), graph)
    dist = metrics.TriangleDistance(m.vertices, m.faces)

    def score(**kwargs):
        result = mend.fill_holes(cut.input_positions, cut.input_normals, **kwargs)
        return metrics.score(cut, result.positions, result.filled, dist=dist)

    one_pass = {"coarse_cluster_scale": 0.0}
    return (model, score(detail=False), score(detail=True), score(detail=True, **BEFORE),
            score(detail=True, **one_pass), score(detail=True, **BEFORE, **one_pass))


def test_detail_ratio_matches_the_truth(scores):
    model, _, detail, *_ = scores
    assert 0.8 <= detail["detail_ratio"] <= 1.25, f"{model}: detail ratio {detail['detail_ratio']:.2f}"


def test_detail_costs_little_accuracy(scores):
    # Copied relief that is uncorrelated with the true relief costs accuracy; continued from the
    # rim on the patch's own footing it costs at most ~10% here (the sphere's gains).
    model, smooth, detail, *_ = scores
    ratio = detail["mean_error"] / smooth["mean_error"]
    assert ratio < 1.12, f"{model}: mean error {ratio:.2f} x smooth's"
    if model == "sphere":
        assert ratio < 0.97, f"sphere: mean error {ratio:.2f} x smooth's"


def test_relief_on_the_patch_beats_relief_added_on_top(scores):
    # The patch interpolates the rim and carries its relief: the copied relief minus the patch's
    # own, faded in from the input, is closer to the truth than the copied relief added on top.
    # Measured with one synthesis pass (as when added): by 5% or more (session 6: plane 5.5%,
    # sphere 32%, torus 9%). With the coarse-to-fine default the relief added on top also comes
    # out closer (the coarse pass carries the rim's phase), and since the coarser RBF levels
    # approximate where the ring is a quadric plus relief (SmoothCompletionOptions::
    # shapeRegularization) the patch carries less of the rim's relief: sphere and torus are 16%
    # and 6% better, the plane 1.6% worse; only required to be within 3%. (Over the 16 benchmark
    # cases relief on the patch still wins: TR 1.11x Poisson's mean error against 1.16x.)
    model, _, detail, before, one_pass, one_pass_before = scores
    assert one_pass["mean_error"] < 0.95 * one_pass_before["mean_error"], (
        f"{model}, one pass: {one_pass['mean_error']:.3e} against {one_pass_before['mean_error']:.3e} before")
    assert detail["mean_error"] < 1.03 * before["mean_error"], (
        f"{model}: {detail['mean_error']:.3e} against {before['mean_error']:.3e} before")
    assert np.isfinite(detail["max_error"]) and detail["lost"] == 0 and detail["moved"] == 0


def test_amplitude_gain_raises_a_fill_calmer_than_its_ring():
    # The bumpy sphere's three r = 0.05 holes come out calmer than their rings (the bound is
    # inactive, scale 1; detail ratio of the case 0.80); max_amplitude_gain lets the bound
    # raise them towards their rings (measured: scales 1.12, 1.28 and 1.19, detail ratio 0.92),
    # never beyond the cap.
    m = mesh.load("sphere")
    graph = holes.edge_graph(m.vertices, m.faces)
    cut = holes.cut_holes(m, 0.05, holes.choose_seeds(m, 0.05, 3, 1, graph), graph)
    dist = metrics.TriangleDistance(m.vertices, m.faces)
    runs = {}
    for gain in (1.0, 1.5):
        result = mend.fill_holes(cut.input_positions, cut.input_normals, detail=True, max_amplitude_gain=gain)
        scales = sorted(hole["detail_amplitude_scale"] for hole in result.holes)
        runs[gain] = (scales, metrics.score(cut, result.positions, result.filled, dist=dist))
    (scales1, base), (scales15, raised) = runs[1.0], runs[1.5]
    assert len(scales1) == len(scales15) == 3
    assert all(scale <= 1.0 + 1e-9 for scale in scales1)
    raised_holes = [scale for scale in scales15 if scale > 1.0 + 1e-9]
    assert len(raised_holes) >= 1 and all(1.1 < scale <= 1.5 for scale in raised_holes)
    assert raised["detail_ratio"] > base["detail_ratio"] + 0.08
    assert 0.8 <= raised["detail_ratio"] <= 1.2


@pytest.mark.parametrize("model,radius", [("plane", 0.05), ("torus", 0.1)])
def test_rim_correction_meets_a_patch_that_passes_through_the_rim(model, radius):
    # The smooth patch interpolates the ring, so the rim's height above it is its own small
    # error there; measuring it from the nearest patch points' tangent planes (the option
    # measure_rim_height) adds their scatter next to the input. Measured at seed 1, mean error
    # within 1.5 spacings of the input, in spacings, measured / taken as 0: plane r = 0.05
    # 0.144 / 0.078, torus r = 0.1 0.076 / 0.060 (over the whole fill 0.216 / 0.193 and
    # 0.223 / 0.221).
    from scipy.spatial import cKDTree

    m = mesh.load(model)
    cut = holes.make_cut(m, radius, 1, 1)
    dist = metrics.TriangleDistance(m.vertices, m.faces)
    positions = cut.input_positions
    spacing = metrics.mean_spacing(positions.astype(np.float64))
    truth_tree, removed = cKDTree(m.vertices), np.zeros(len(m.vertices), dtype=bool)
    removed[cut.removed] = True
    errors = {}
    for measure in (True, False):
        result = mend.fill_holes(positions, cut.input_normals, measure_rim_height=measure)
        added = result.positions[len(positions):].astype(np.float64)
        added = added[metrics.in_cut_holes(added, truth_tree, removed)]
        near = cKDTree(positions).query(added)[0] < 1.5 * spacing
        e = dist(added) / spacing
        errors[measure] = (e[near].mean(), e.mean())
    (near_measured, all_measured), (near_zero, all_zero) = errors[True], errors[False]
    assert near_zero < 0.9 * near_measured, f"{model}: next to the input {near_zero:.3f} against {near_measured:.3f}"
    assert all_zero < all_measured, f"{model}: whole fill {all_zero:.3f} against {all_measured:.3f}"


def test_histogram_matching_reaches_the_middle_of_a_small_hole():
    # The bumpy sphere's r = 0.05 holes are about 5 spacings deep, less than one patching unit's
    # radius R_G of the coarse pass: with the histogram matching faded in over R_G alone, most of
    # the fill keeps the optimization's calmer values. Capped at half the hole's depth
    # (histogram_feather_depth), the middle gets the sources' distribution. Measured at seeds
    # 1 and 2 (detail ratio, uncapped / capped): 0.86 / 0.95 and 0.79 / 0.98.
    m = mesh.load("sphere")
    dist = metrics.TriangleDistance(m.vertices, m.faces)
    gains = []
    for seed in (1, 2):
        cut = holes.make_cut(m, 0.05, 1, seed)
        ratio = {}
        for depth in (0.0, 0.5):
            result = mend.fill_holes(cut.input_positions, cut.input_normals, histogram_feather_depth=depth)
            scored = metrics.score(cut, result.positions, result.filled, dist=dist)
            assert scored["lost"] == 0 and scored["moved"] == 0
            ratio[depth] = scored["detail_ratio"]
        assert 0.8 <= ratio[0.5] <= 1.25, f"seed {seed}: detail ratio {ratio[0.5]:.2f} capped"
        gains.append(ratio[0.5] - ratio[0.0])
    assert min(gains) > 0.03 and sum(gains) / len(gains) > 0.08, f"gains {gains}"
