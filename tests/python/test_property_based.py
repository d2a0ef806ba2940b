"""Property-based (hypothesis): random clouds at random scales and offsets, with random option
values from the registry's ranges, never crash, hang, lose or move an input point, or leave a
partial file, through the Python API and the CLI. Bounded: a few dozen small examples, a
deadline per example and a timeout per CLI run (about 20 s in all).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis", reason="python3-hypothesis is not installed (scripts/setup.sh)")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import mend  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bad_input_corpus as corpus  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
CLI = Path(os.environ.get("MEND_CLI", REPO / "build" / "bin" / "mend"))

#: Options drawn at random, each within the registry's own range. The costly ones (base_k,
#: detail iterations, source grids, voxel size) stay at their defaults: their cost is bounded by
#: their ranges, but a few dozen examples must run in seconds.
RANDOM_OPTIONS = ("threshold", "boundary_k", "link_radius", "min_points", "normal_k", "min_regularity", "detail",
                  "seed", "attribute_k", "base_offset", "disk_packing", "detail_k", "grid_resolution")

SHAPES = ("sphere_cap", "plane_with_hole", "noise", "line", "clusters")


def _shape(kind, n, rng):
    if kind == "sphere_cap":
        p = rng.normal(size=(n, 3))
        p /= np.linalg.norm(p, axis=1, keepdims=True)
        return p[p[:, 2] < 0.7] if (p[:, 2] < 0.7).sum() >= 3 else p
    if kind == "plane_with_hole":
        p = np.column_stack([rng.uniform(-1, 1, n), rng.uniform(-1, 1, n), np.zeros(n)])
        keep = np.linalg.norm(p[:, :2], axis=1) > 0.3
        return p[keep] if keep.sum() >= 3 else p
    if kind == "noise":
        return rng.uniform(-1, 1, (n, 3))
    if kind == "line":
        t = rng.uniform(0, 1, n)
        return np.column_stack([t, 2 * t, -t])
    centres = rng.uniform(-5, 5, (3, 3))
    return centres[rng.integers(0, 3, n)] + 0.01 * rng.normal(size=(n, 3))


@st.composite
def clouds(draw):
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    kind = draw(st.sampled_from(SHAPES))
    n = draw(st.one_of(st.integers(1, 40), st.integers(300, 1500)))
    scale = 10.0 ** draw(st.floats(-8.0, 10.0))  # spacings about 1e-9 to 1e9
    offset = draw(st.sampled_from([0.0, 1.0, 1e6])) * scale * 1e2
    if draw(st.booleans()) and scale < 1e8:
        offset = draw(st.sampled_from([0.0, 1e30]))  # coordinates up to 1e30
    positions = (_shape(kind, n, rng) * scale + offset).astype(np.float32)
    normals = None
    choice = draw(st.sampled_from(["none", "exact", "random_sign", "zero_rows"]))
    if choice != "none":
        normals = rng.normal(size=positions.shape).astype(np.float32)
        if choice == "zero_rows":
            normals[::3] = 0.0
        if choice == "random_sign":
            normals *= np.where(rng.random(len(normals)) < 0.5, -1, 1)[:, None].astype(np.float32)
    return positions, normals


@st.composite
def option_values(draw):
    values = {}
    for name in draw(st.lists(st.sampled_from(RANDOM_OPTIONS), max_size=4, unique=True)):
        spec = mend.OPTIONS[name]
        if spec.kind == "flag":
            values[name] = draw(st.integers(0, 1))
        elif spec.kind == "integer":  # the low end of wide ranges (seed, min_points): cost stays small
            values[name] = draw(st.integers(int(spec.minimum), int(min(spec.maximum, spec.minimum + 64))))
        else:
            values[name] = draw(st.floats(spec.minimum, spec.maximum))
    values.setdefault("detail", draw(st.integers(0, 1)))
    if values.get("detail_k", 0) >= mend.OPTIONS["base_k"].default:
        values["detail_k"] = 16
    return values


def _same_rows(positions, original):
    n = len(original)
    return len(positions) >= n and np.array_equal(np.asarray(positions[:n]).view(np.uint32), original.view(np.uint32))


#: Fixed examples (derandomize) so a run is reproducible; no example database in the tree.
SETTINGS = dict(database=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow,
                                                                         HealthCheck.data_too_large])


@settings(max_examples=60, deadline=20000, **SETTINGS)
@given(cloud=clouds(), options=option_values())
def test_api_fill_never_loses_a_point(tmp_path_factory, cloud, options):
    positions, normals = cloud
    before = positions.copy()
    try:
        result = mend.fill_holes(positions, normals, {"label": np.arange(len(positions), dtype=np.int32)}, **options)
    except ValueError as error:  # an input error with a message (too few points, ...) is fine
        assert str(error)
        return
    assert np.array_equal(positions.view(np.uint32), before.view(np.uint32)), "the caller's array changed"
    assert _same_rows(result.positions, positions)
    assert np.array_equal(result.attributes["label"][: len(positions)], np.arange(len(positions)))
    assert np.isfinite(result.positions[len(positions):]).all()
    folder = tmp_path_factory.mktemp("api")
    mend.write_ply(folder / "out.ply", mend.PointCloud(result.positions, result.normals, result.attributes))
    assert [p.name for p in folder.iterdir()] == ["out.ply"]
    assert _same_rows(mend.read_ply(folder / "out.ply").positions, positions)


@pytest.mark.skipif(not CLI.exists(), reason=f"{CLI} not built")
@settings(max_examples=15, deadline=None, **SETTINGS)
@given(cloud=clouds(), options=option_values())
def test_cli_fill_never_loses_a_point_or_leaves_a_partial_file(tmp_path_factory, cloud, options):
    positions, normals = cloud
    folder = tmp_path_factory.mktemp("cli")
    source = folder / "in.ply"
    case = {"positions": positions, "normals": normals, "attributes": {"intensity": np.zeros(len(positions), np.uint8)}}
    corpus.write_cloud_ply(source, case)
    original = source.read_bytes()
    flags = [item for name, value in options.items() for item in ("--set", f"{name}={value!r}")]
    run = subprocess.run([str(CLI), "fill", str(source), "-o", str(source), "-q", *flags], capture_output=True,
                         text=True, timeout=60)  # a hang fails here
    assert run.returncode in (0, 3, 6), (run.returncode, run.stderr)
    assert sorted(p.name for p in folder.iterdir()) == ["in.ply"], "a temporary or partial file was left"
    if run.returncode == 3:
        assert source.read_bytes() == original and run.stderr.startswith("mend fill: ")
        return
    assert _same_rows(mend.read_ply(source).positions, positions)
