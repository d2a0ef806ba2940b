"""Holes told from borders by the surface's closure, on the benchmark's real models (the corpus
in ../shared/corpus and glmark2's models) with holes cut out of them, as bench/detection.py
measures it. Uses Debian's /usr/bin/python3 (scipy for the hole cutting)."""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))
pytest.importorskip("scipy")

import mend  # noqa: E402
from mendbench import holes, mesh, methods, metrics, runner  # noqa: E402

MODELS = {m.name: m for m in mesh.MODEL_LIST}
# cut holes (seed 1, every model) whose rim the hole loops trace whole (runner.rim_coverage >= 0.8)
WHOLE_RIMS = 161


def _model_or_skip(name):
    try:
        return runner._model(name)
    except (FileNotFoundError, OSError) as exc:
        pytest.skip(f"{name}: {exc}")


def _cut(name, radius, count, seed):
    m, truth, graph = _model_or_skip(name)
    cut = holes.cut_holes(m, radius, holes.choose_seeds(m, radius, count, seed, graph), graph)
    return cut, truth


def _found(cut, truth, detection):
    """Per cut hole: the kinds of the loops detection found around it."""
    per_hole = runner.cut_hole_loops(cut, methods.loops_of(detection), [lp.id for lp in detection.holes], truth.spacing)
    return [[lp["kind"] for lp in hole["loops"]] for hole in per_hole]


@pytest.mark.parametrize("name", [m.name for m in mesh.MODEL_LIST])
def test_kind_follows_the_closure(name):
    """An open sheet has one border, its longest loop, and holes inside it; a closed model has
    only holes. The closure (about 1 closed, 0 a sheet) is reported with every loop's reason."""
    cut, truth = _cut(name, 0.1, 1, 1)
    det = mend.detect_holes(cut.input_positions, cut.input_normals)
    assert det.loops, name
    for loop in det.loops:
        assert f"closure {det.closure:.2f}" in loop.reason, loop.reason
    if MODELS[name].sheet:
        assert abs(det.closure) < 0.5, det.closure
        assert [lp.kind for lp in det.loops].count("border") == 1
        longest = max(det.loops, key=lambda lp: lp.perimeter)
        assert longest.kind == "border"
    elif name != "beetle":  # beetle (open along several edges) lies at 0.48-0.51: either is right
        assert det.closure >= 0.5, det.closure
        assert not det.borders, [lp.reason for lp in det.borders]


def test_cut_holes_are_found_as_holes_on_every_model():
    """Every model, r = 0.05 and 0.1, one and three holes, seed 1: the share of cut holes found
    as holes, and of those whose rim the hole loops trace whole. Measured 170 of 176 found and
    161 traced whole (the misses: five holes of the coarse knight, four of them r = 0.05, and one
    r = 0.05 hole of decimated-max among three); the bound
    catches a loss of three holes. No cut hole comes out as a border only."""
    found = border_only = total = whole = 0
    missed = []
    for name in mesh.names():
        for radius in (0.05, 0.1):
            for count in (1, 3):
                try:
                    cut, truth = _cut(name, radius, count, 1)
                except ValueError:  # no placement for the holes on this model
                    continue
                det = mend.detect_holes(cut.input_positions, cut.input_normals)
                rims = runner.rim_coverage(cut, methods.loops_of(det), truth.spacing)
                for kinds, rim in zip(_found(cut, truth, det), rims):
                    total += 1
                    whole += not rim < 0.8  # NaN: no rim rows to trace
                    found += "hole" in kinds
                    border_only += bool(kinds) and "hole" not in kinds
                    if "hole" not in kinds:
                        missed.append(f"{name} r={radius} x{count}")
    print(f"cut holes found as holes: {found} of {total}, rim traced whole: {whole}; missed: {missed}")
    assert total >= 170
    assert border_only == 0
    assert found >= 0.9 * total, missed
    assert whole >= WHOLE_RIMS - 3, whole


def test_openings_keep_the_users_choice_and_fill_says_what_it_left_open():
    """The face's neck is a hole of a closed surface (its reason says so); a fill that names
    other loops leaves it open and reports why, and an open sheet's border is reported as left
    open with the option that fills it."""
    m, _, _ = _model_or_skip("face")
    positions = np.ascontiguousarray(m.vertices, np.float32)
    normals = None if m.normals is None else np.ascontiguousarray(m.normals, np.float32)
    det = mend.detect_holes(positions, normals)
    neck = max(det.loops, key=lambda lp: lp.perimeter)
    assert neck.kind == "hole" and "closes around it" in neck.reason
    others = [lp.id for lp in det.loops if lp.id != neck.id]
    if others:
        res = mend.fill_holes(positions, normals, detection=det, holes=others, detail=False)
        left = {item["id"]: item for item in res.left_open}
        assert neck.id in left and "ids" in left[neck.id]["reason"], res.left_open

    cut, _ = _cut("sheet", 0.1, 1, 1)
    res = mend.fill_holes(cut.input_positions, cut.input_normals, detail=False)
    assert abs(res.closure) < 0.5
    borders = [item for item in res.left_open if item["kind"] == "border"]
    assert len(borders) == 1 and "include_borders" in borders[0]["reason"], res.left_open
    assert res.added > 0, "the cut hole inside the border is filled"


@pytest.mark.parametrize(
    "name, radius, count, seed, least",
    [("decimated-knight", 0.1, 1, 2, [1.0]), ("decimated-knight", 0.1, 3, 2, [1.0, 1.0, 1.0]),
     ("cat", 0.05, 3, 2, [1.0, 1.0, 1.0])],
)
def test_small_holes_are_found_past_loops_round_covered_surface(name, radius, count, seed, least):
    """Holes of 11-19 removed vertices on the 502-vertex knight and the cat: the cheapest loop
    through their rim's seed ran round surface that is there (covered, later dropped), and
    claimed the rim's candidates with it, so the hole was never traced: coverage 0 on each of
    these holes. Such a loop now fails like one that does not close, and the rim is traced from
    the next seed. The bounds are the coverages measured, less 0.05 (the knight's second hole of
    seed 2, a 5-point rim that the wide gate cuts twice, is whole since the narrow gate's retry
    after a failed path: 0.75 before)."""
    cut, truth = _cut(name, radius, count, seed)
    res = mend.fill_holes(cut.input_positions, cut.input_normals, detail=False)
    score = metrics.score(cut, res.positions, res.filled, truth)
    assert all(c >= low - 0.05 for c, low in zip(score["coverage_per_hole"], least)), score["coverage_per_hole"]
    assert score["phantom"] == 0, score["phantom"]
