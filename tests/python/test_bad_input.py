"""Bad input through the CLI (build/bin/mend) and the Python API: every case of
tests/python/bad_input_corpus.py gives its documented outcome (docs/robustness.md) and never
loses, reorders or moves an input point.

The CLI is $MEND_CLI when set, else <repo>/build/bin/mend; CLI tests skip when it is missing.
"""

from __future__ import annotations

import os
import re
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

#: Known bugs in other people's stages: (case, front end / check) -> reason. Each is an xfail
#: (strict=False) so the suite stays green until the owner fixes it; docs/robustness.md lists them.
KNOWN_BUGS: dict = {}  # none open


def _xfail_if_known(case, check):
    reason = KNOWN_BUGS.get((case, check))
    if reason:
        pytest.xfail(reason)  # stops here: the assertion below would fail


@pytest.fixture(scope="module")
def cloud_files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("corpus")
    files = {}
    for name, make in corpus.CLOUD_CASES.items():
        case = make()
        path = folder / f"{name}.ply"
        corpus.write_cloud_ply(path, case)
        files[name] = (path, case)
    for name, make in corpus.FILE_CASES.items():
        path = folder / f"{name}.ply"
        path.write_bytes(make())
        files[name] = (path, None)
    return files


def _bits(array):
    return np.ascontiguousarray(array, dtype=np.float32).view(np.uint32)


def _assert_rows_kept(case, positions, normals=None, attributes=None):
    """The first N rows are the input's, in order, bit for bit."""
    n = len(case["positions"])
    assert len(positions) >= n
    assert np.array_equal(_bits(positions[:n]), _bits(case["positions"])), "input positions changed"
    if case["normals"] is not None and normals is not None:
        assert np.array_equal(_bits(normals[:n]), _bits(case["normals"])), "input normals changed"
    if attributes is not None:
        assert np.array_equal(np.asarray(attributes["intensity"])[:n], case["attributes"]["intensity"])


def _run(*args, timeout=300):
    return subprocess.run([str(CLI), *map(str, args)], capture_output=True, text=True, timeout=timeout)


# --------------------------------------------------------------------------- reading keeps everything


@pytest.mark.parametrize("name", sorted(corpus.CLOUD_CASES))
def test_read_ply_keeps_every_row(cloud_files, name):
    path, case = cloud_files[name]
    cloud = mend.read_ply(path)
    _assert_rows_kept(case, cloud.positions, cloud.normals, cloud.attributes)
    assert len(cloud) == len(case["positions"])


@needs_cli
@pytest.mark.parametrize("name", sorted(corpus.CLOUD_CASES))
def test_cli_info_reads_every_cloud(cloud_files, name):
    path, case = cloud_files[name]
    run = _run("info", path)
    assert run.returncode == 0, run.stderr
    assert f"points: {len(case['positions'])}\n" in run.stdout
    if name in corpus.BAD_ROW:
        assert "mean spacing: n/a (non-finite coordinates)" in run.stdout


# --------------------------------------------------------------------------- malformed files


@pytest.mark.parametrize("name", sorted(corpus.FILE_CASES))
def test_read_ply_rejects_malformed_file(cloud_files, name):
    path, _ = cloud_files[name]
    with pytest.raises(mend.InputError, match=re.compile(corpus.FILE_ERRORS[name], re.I)):
        mend.read_ply(path)


@needs_cli
@pytest.mark.parametrize("command", ["info", "detect", "fill"])
@pytest.mark.parametrize("name", sorted(corpus.FILE_CASES))
def test_cli_rejects_malformed_file(cloud_files, tmp_path, name, command):
    path, _ = cloud_files[name]
    out = tmp_path / "out.ply"
    run = _run(command, path) if command == "info" else _run(command, path, "-o", out, "-q")
    assert run.returncode == 3, (run.returncode, run.stderr)
    assert run.stderr.startswith(f"mend {command}: ")
    assert re.search(corpus.FILE_ERRORS[name], run.stderr, re.I), run.stderr
    assert "Traceback" not in run.stderr and len(run.stderr.splitlines()) <= 3
    assert not out.exists()


# --------------------------------------------------------------------------- detect / fill outcomes


@pytest.mark.parametrize("name", sorted(corpus.EXPECTED))
def test_api_detect(name):
    case = corpus.CLOUD_CASES[name]()
    outcome, message = corpus.EXPECTED[name][0]
    before = case["positions"].copy()
    if outcome == "error":
        with pytest.raises(ValueError, match=re.compile(message, re.I)) as error:
            mend.detect_holes(case["positions"], case["normals"])
        if name in corpus.BAD_ROW:
            assert f"row {corpus.BAD_ROW[name]}" in str(error.value)
    else:
        result = mend.detect_holes(case["positions"], case["normals"])
        n = len(before)
        assert result.boundary_probability.shape == (n,) and result.hole_id.shape == (n,)
        assert np.isfinite(result.boundary_probability).all()
        assert ((result.boundary_probability >= 0) & (result.boundary_probability <= 1)).all()
        assert all(loop.id == i for i, loop in enumerate(result.loops))
    assert np.array_equal(_bits(case["positions"]), _bits(before)), "the caller's array was modified"


@pytest.mark.parametrize("name", sorted(corpus.EXPECTED))
def test_api_fill(name):
    case = corpus.CLOUD_CASES[name]()
    outcome, message = corpus.EXPECTED[name][1]
    before = case["positions"].copy()
    if outcome == "error":
        with pytest.raises(ValueError, match=re.compile(message, re.I)) as error:
            mend.fill_holes(case["positions"], case["normals"], case["attributes"])
        if name in corpus.BAD_ROW:
            assert f"row {corpus.BAD_ROW[name]}" in str(error.value)
    else:
        result = mend.fill_holes(case["positions"], case["normals"], case["attributes"])
        _assert_rows_kept(case, result.positions, result.normals, result.attributes)
        n = len(before)
        assert result.input_count == n
        assert np.isfinite(result.positions[n:]).all(), "non-finite new points"
        assert (result.filled[:n] == 0).all() and (result.filled[n:] == 1).all()
        # Only white noise (and a line, which has no surface) is detected on a subset; coincident
        # points are not a subset of the rows.
        assert (result.detection_rows < n) == (name in ("non_uniform_density", "collinear")), result.detection_rows
    assert np.array_equal(_bits(case["positions"]), _bits(before)), "the caller's array was modified"


#: Where the holes of a case are (centres; each hole loop must have its centroid near one).
HOLE_CENTERS = {"non_uniform_density": ([1.5, 0.5, 0.0], 0.1)}

#: What detection must find (holes, borders); None: any number.
FINDS = {
    "coplanar": (0, 1), "coplanar_with_hole": (1, 1), "duplicate_points": (1, 0), "all_duplicates": (0, 0),
    "zero_normals": (1, 0), "some_zero_normals": (1, 0), "missing_normals": (1, 0), "offset_1e6": (1, 0),
    "non_uniform_density": (1, 1), "no_hole": (0, 0), "hole_larger_than_half": (None, None),
    "two_touching_holes": (None, 0), "mesh_with_faces": (1, 0), "collinear": (0, 0),
}


@pytest.mark.parametrize("name", sorted(FINDS))
def test_api_detect_finds_the_holes(name):
    case = corpus.CLOUD_CASES[name]()
    result = mend.detect_holes(case["positions"], case["normals"])
    holes, borders = FINDS[name]
    found = (len(result.holes), len(result.borders))
    center, tolerance = HOLE_CENTERS.get(name, (None, None))
    misplaced = center is not None and any(np.linalg.norm(np.subtract(loop.centroid, center)) > tolerance
                                           for loop in result.holes)
    _xfail_if_known(name, "finds") if misplaced or (holes is not None and found[0] != holes) or (
        borders is not None and found[1] != borders) else None
    assert not misplaced, [loop.centroid for loop in result.holes]
    if holes is not None:
        assert found[0] == holes, found
    if borders is not None:
        assert found[1] == borders, found
    if name == "two_touching_holes":
        assert found[0] >= 1  # the missing region is connected: one loop around both caps is right


def test_offset_does_not_change_detection():
    """1e6 offsets: the same loops (sizes in scene units) as the cloud at the origin."""
    moved = corpus.offset_1e6()
    base = corpus.sphere_with_hole()
    at_origin = mend.detect_holes(base["positions"] * 100.0, base["normals"])
    far = mend.detect_holes(moved["positions"], moved["normals"])
    assert [loop.kind for loop in far.loops] == [loop.kind for loop in at_origin.loops]
    for a, b in zip(far.loops, at_origin.loops):
        assert abs(a.diameter - b.diameter) < 0.05 * b.diameter


@pytest.mark.parametrize("name", ["zero_normals", "some_zero_normals", "missing_normals", "offset_1e6",
                                  "duplicate_points", "coplanar_with_hole", "mesh_with_faces", "scale_1e_minus_4",
                                  "spacing_1e_minus_9", "spacing_1e9", "coordinates_1e30", "random_sign_normals",
                                  "alternating_normals"])
def test_api_fill_patch_is_sane(name):
    """New points lie near the surface the hole was cut from."""
    case = corpus.CLOUD_CASES[name]()
    result = mend.fill_holes(case["positions"], case["normals"], case["attributes"])
    n = len(case["positions"])
    new = result.positions[n:].astype(np.float64)
    assert len(new) > 0
    if name == "coplanar_with_hole":
        assert np.abs(new[:, 2]).max() < 0.02
        return
    center, radius = corpus.SPHERES.get(name, (0.0, 1.0))
    error = np.abs(np.linalg.norm(new - center, axis=1) - radius).max() / radius
    if error >= 0.05:
        _xfail_if_known(name, "sane")
    assert error < 0.05, error


# --------------------------------------------------------------------------- the CLI, same contract


@needs_cli
@pytest.mark.parametrize("command", ["detect", "fill"])
@pytest.mark.parametrize("name", sorted(corpus.EXPECTED))
def test_cli(cloud_files, tmp_path, name, command):
    path, case = cloud_files[name]
    out = tmp_path / "out.ply"
    outcome, message = corpus.EXPECTED[name][0 if command == "detect" else 1]
    run = _run(command, path, "-o", out, "-q")
    if outcome == "error":
        assert run.returncode == 3, (run.returncode, run.stderr)
        assert run.stderr.startswith(f"mend {command}: ")
        assert re.search(message, run.stderr, re.I), run.stderr
        if name in corpus.BAD_ROW:
            assert f"point {corpus.BAD_ROW[name]} " in run.stderr
        assert not out.exists()
        return
    assert run.returncode == 0, (run.returncode, run.stderr)
    # White-noise sampling is said, with its regularity (0.49), even under -q. A line of points
    # scores 0.28 too (its 16th neighbour is 8 spacings away, not 2.3): it has no surface, so no
    # loops either way.
    irregular = re.search(r"irregular sampling \(regularity 0\.\d\d\): detected on a blue-noise subset of \d+ of \d+ "
                          r"points", run.stdout)
    assert bool(irregular) == (name in ("non_uniform_density", "collinear")), run.stdout
    result = mend.read_ply(out)
    _assert_rows_kept(case, result.positions, result.normals, result.attributes)
    n = len(case["positions"])
    if command == "detect":
        assert len(result) == n
        assert set(result.attributes) >= {"boundary_probability", "hole_id"}
    else:
        assert (result.attributes["filled"][:n] == 0).all() and (result.attributes["filled"][n:] == 1).all()
        assert np.isfinite(result.positions[n:]).all()
    if case.get("faces"):
        assert result._ply is not None and "face" in [e for e in result._ply.element_names] \
            if hasattr(result._ply, "element_names") else True


@needs_cli
def test_cli_usage_errors(tmp_path):
    assert _run().returncode == 2
    assert _run("frobnicate").returncode == 2
    assert _run("detect", "x.ply").returncode == 2
    assert _run("fill", "x.ply").returncode == 2
    missing = _run("detect", tmp_path / "missing.ply", "-o", tmp_path / "o.ply")
    assert missing.returncode == 3 and "missing.ply" in missing.stderr
    directory = _run("info", tmp_path)
    assert directory.returncode == 3, directory.stderr


@needs_cli
def test_cli_unwritable_output_is_exit_4(cloud_files, tmp_path):
    path, _ = cloud_files["coplanar_with_hole"]
    for command in ("detect", "fill"):
        run = _run(command, path, "-o", tmp_path / "no" / "such" / "dir" / "out.ply", "-q")
        assert run.returncode == 4, (command, run.returncode, run.stderr)
