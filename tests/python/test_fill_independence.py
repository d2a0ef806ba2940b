"""A hole's fill does not depend on which other holes are filled with it, on a real model (the
lion with a hole cut out, glmark2/corpus via bench/mendbench). Uses Debian's /usr/bin/python3
(scipy for the hole cutting)."""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))
pytest.importorskip("scipy")

import mend  # noqa: E402
from mendbench import holes, runner  # noqa: E402


def test_a_hole_fills_the_same_alone_or_with_the_others():
    """The lion with one r = 0.1 hole (seed 2) has eight loops; their detail regions overlap the
    cut hole's. Filled alone (by id) or with all the others, the cut hole's new points are the
    same bit for bit, and so is its report (the detail kept or dropped)."""
    try:
        m, _, graph = runner._model("lion")
    except (FileNotFoundError, OSError) as exc:
        pytest.skip(f"lion: {exc}")
    cut = holes.cut_holes(m, 0.1, holes.choose_seeds(m, 0.1, 1, 2, graph), graph)
    p, n = cut.input_positions, cut.input_normals
    det = mend.detect_holes(p, n)
    assert len(det.holes) >= 3
    # the loop of the cut hole: the one whose points lie nearest the removed vertices
    removed = cut.removed_positions
    nearest = [np.median(np.min(np.linalg.norm(p[np.asarray(lp.points)][:, None] - removed[None], axis=2), axis=1))
               for lp in det.holes]
    hole = det.holes[int(np.argmin(nearest))].id
    together = mend.fill_holes(p, n, detection=det)
    alone = mend.fill_holes(p, n, detection=det, holes=[hole])
    rows = lambda res: np.asarray(res.positions)[np.asarray(res.filled).astype(bool)
                                                 & (np.asarray(res.attributes["hole_id"]) == hole)]
    report = lambda res: next(h for h in res.holes if h["id"] == hole)
    assert len(rows(alone)) > 50
    np.testing.assert_array_equal(rows(together), rows(alone))
    for key in ("detail_amplitude_scale", "detail_fallback", "detail_low_pass_left"):
        assert report(together)[key] == report(alone)[key], key
