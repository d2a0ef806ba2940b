"""Issue #23: the fill does not depend on the scan's units (spacings 1e-9 to 1e9, coordinates up
to 1e30 give the unit sphere's fill up to scale), a hole that fails is never a silent "filled",
and unoriented input normals are re-oriented for the computation with a warning while the
output keeps the input's values.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import mend

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bad_input_corpus as corpus  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
CLI = Path(os.environ.get("MEND_CLI", REPO / "build" / "bin" / "mend"))
needs_cli = pytest.mark.skipif(not CLI.exists(), reason=f"{CLI} not built")


def _run(*args):
    return subprocess.run([str(CLI), *map(str, args)], capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def unit_fill():
    case = corpus.sphere_with_hole()
    return mend.fill_holes(case["positions"], case["normals"])


@pytest.mark.parametrize("name, factor", [("scale_1e_minus_4", 1e-4), ("spacing_1e_minus_9", 1e-9 / 0.062),
                                          ("spacing_1e9", 1e9 / 0.062), ("coordinates_1e30", 1e30)])
def test_any_scale_fills_like_the_unit_sphere(unit_fill, name, factor):
    case = corpus.CLOUD_CASES[name]()
    result = mend.fill_holes(case["positions"], case["normals"])
    n = len(case["positions"])
    unit_new = unit_fill.positions[n:].astype(np.float64)
    new = result.positions[n:].astype(np.float64) / factor
    assert len(new) == len(unit_new) > 0, "a different number of points than at unit scale"
    assert [hole["error"] for hole in result.holes] == [""]
    # Same shape up to scale: float rounding of the scaled input only (a spacing is 0.062).
    assert np.abs(new - unit_new).max() < 1e-3
    assert result.spacing == pytest.approx(unit_fill.spacing * factor, rel=1e-5)


@needs_cli
def test_cli_fills_the_small_sphere(tmp_path):
    counts = {}
    for name in ("no_scale", "scale_1e_minus_4"):
        case = corpus.sphere_with_hole() if name == "no_scale" else corpus.CLOUD_CASES[name]()
        source, out = tmp_path / f"{name}.ply", tmp_path / f"{name}_out.ply"
        corpus.write_cloud_ply(source, case)
        run = _run("fill", source, "-o", out, "-q")
        assert run.returncode == 0, run.stderr
        assert "1 filled, 0 failed" in run.stdout, run.stdout
        counts[name] = len(mend.read_ply(out)) - len(case["positions"])
    assert counts["scale_1e_minus_4"] == counts["no_scale"] > 0


@needs_cli
@pytest.mark.parametrize("radius", [1e-30, 1e-9 / 0.062, 1e30, 1e37])
def test_cli_detect_and_info_at_extreme_scales(tmp_path, radius):
    """Radius 1e37 and 1e-30 gave "mean spacing: 0" and no loop."""
    case = corpus._scaled(radius)
    source = tmp_path / "in.ply"
    corpus.write_cloud_ply(source, case)
    run = _run("detect", source, "-o", tmp_path / "out.ply")
    assert run.returncode == 0, run.stderr
    assert "1 hole(s)" in run.stdout, run.stdout
    info = _run("info", source)
    spacing = float(info.stdout.split("mean spacing:")[1].split()[0])
    assert spacing == pytest.approx(0.062 * radius, rel=0.05)
    run = _run("fill", source, "-o", tmp_path / "filled.ply", "-q", "--detail", "off")
    assert run.returncode == 0 and "1 filled, 0 failed" in run.stdout, run.stdout + run.stderr
    new = mend.read_ply(tmp_path / "filled.ply").positions[len(case["positions"]):].astype(np.float64)
    assert len(new) > 0 and np.abs(np.linalg.norm(new, axis=1) / radius - 1.0).max() < 0.05


def test_computing_frame_keeps_unit_clouds_bit_for_bit():
    """A cloud around the origin is only scaled by a power of two: the frame loses no bit, so
    results at the project's usual scales are what they were before the frame existed."""
    case = corpus.sphere_with_hole()
    scaled = (case["positions"] * np.float32(2.0 ** -20)).astype(np.float32)
    a = mend.fill_holes(case["positions"], case["normals"], seed=4)
    b = mend.fill_holes(scaled, case["normals"], seed=4)
    n = len(case["positions"])
    assert np.array_equal(a.positions[n:] * np.float32(2.0 ** -20), b.positions[n:])
    assert np.array_equal(a.normals[n:], b.normals[n:])


# --------------------------------------------------------------------------- normals


@pytest.mark.parametrize("name", ["random_sign_normals", "alternating_normals"])
def test_unoriented_normals_give_the_right_patch(name):
    case = corpus.CLOUD_CASES[name]()
    result = mend.fill_holes(case["positions"], case["normals"])
    n = len(case["positions"])
    radius = np.linalg.norm(result.positions[n:].astype(np.float64), axis=1)
    assert len(radius) > 0
    assert np.abs(radius - 1.0).max() < 0.05, (radius.min(), radius.max())
    assert np.array_equal(result.normals[:n].view(np.uint32), case["normals"].view(np.uint32))
    assert any("not consistently oriented" in warning for warning in result.warnings), result.warnings


def test_api_has_no_warning_for_consistent_normals(unit_fill):
    assert unit_fill.warnings == []


@needs_cli
def test_cli_warns_about_unoriented_normals(tmp_path):
    source = tmp_path / "in.ply"
    corpus.write_cloud_ply(source, corpus.random_sign_normals())
    run = _run("fill", source, "-o", tmp_path / "out.ply", "-q")
    assert run.returncode == 0, run.stderr
    assert "not consistently oriented" in run.stderr
    consistent = tmp_path / "ok.ply"
    corpus.write_cloud_ply(consistent, corpus.sphere_with_hole())
    run = _run("fill", consistent, "-o", tmp_path / "out.ply", "-q")
    assert "oriented" not in run.stderr
