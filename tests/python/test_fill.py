"""mend.fill_holes: input rows kept bit for bit, new points inside the hole, attributes extended,
detail synthesized (both operators, deterministic for a seed, relief in the hole)."""

import numpy as np
import pytest

import mend


def _plane_with_hole(radius=9.0, side=70, seed=5):
    rng = np.random.default_rng(seed)
    grid = np.stack(np.meshgrid(np.arange(side), np.arange(side), indexing="ij"), -1).reshape(-1, 2).astype(np.float64)
    grid += rng.uniform(-0.25, 0.25, grid.shape)
    grid -= (side - 1) / 2.0
    points = np.column_stack([grid, 0.002 * (grid ** 2).sum(1)]).astype(np.float32)
    gradient = np.column_stack([-0.004 * grid, np.ones(len(grid))])
    normals = (gradient / np.linalg.norm(gradient, axis=1, keepdims=True)).astype(np.float32)
    keep = np.hypot(points[:, 0], points[:, 1]) > radius
    return points[keep], normals[keep], int((~keep).sum())


def test_fill_keeps_input_rows_and_adds_points_in_the_hole():
    points, normals, removed = _plane_with_hole()
    intensity = points[:, 0].astype(np.float64) * 2.0
    label = np.full(len(points), 3, dtype=np.uint8)
    colour = np.tile(np.array([[10, 20, 30]], dtype=np.uint8), (len(points), 1))
    result = mend.fill_holes(points, normals, {"intensity": intensity, "label": label, "rgb": colour}, detail=False)

    n = len(points)
    assert result.input_count == n
    assert result.positions.dtype == np.float32 and result.positions.shape[1] == 3
    assert result.positions[:n].tobytes() == points.tobytes()
    assert result.normals[:n].tobytes() == normals.tobytes()
    assert result.attributes["intensity"][:n].tobytes() == intensity.tobytes()
    assert result.attributes["label"][:n].tobytes() == label.tobytes()
    assert result.attributes["rgb"].shape == (len(result.positions), 3)

    added = result.positions[n:]
    assert 0.8 * removed <= len(added) <= 1.25 * removed
    assert np.all(np.hypot(added[:, 0], added[:, 1]) < 9.0 + 1.5)
    # On the paraboloid z = 0.002 r^2 within a small fraction of a spacing.
    assert np.max(np.abs(added[:, 2] - 0.002 * (added[:, :2] ** 2).sum(1))) < 0.05
    assert np.allclose(np.linalg.norm(result.normals[n:], axis=1), 1.0, atol=1e-4)
    assert np.all(result.normals[n:, 2] > 0.95)  # oriented like the rim

    assert result.filled.dtype == np.uint8 and result.hole_id.dtype == np.int32
    assert np.all(result.filled[:n] == 0) and np.all(result.filled[n:] == 1)
    hole_ids = {hole["id"] for hole in result.holes}
    assert set(np.unique(result.hole_id[n:])) <= hole_ids
    assert sum(hole["added"] for hole in result.holes) == len(added)
    assert np.all(result.attributes["label"][n:] == 3)
    assert np.all(result.attributes["rgb"][n:] == [10, 20, 30])
    assert result.attributes["intensity"].dtype == np.float64
    assert np.all(np.abs(result.attributes["intensity"][n:]) <= np.abs(intensity).max())
    assert "smooth completion" in result.timings
    assert "detail synthesis" not in result.timings
    assert result.detail.dtype == np.float32 and np.all(result.detail == 0)


def test_fill_accepts_a_point_cloud_and_is_deterministic():
    points, normals, _ = _plane_with_hole(seed=8)
    cloud = mend.PointCloud(positions=points, normals=normals, attributes={"w": np.ones(len(points), np.float32)})
    first = mend.fill_holes(cloud, seed=3)
    second = mend.fill_holes(cloud, seed=3)
    assert first.added > 0
    assert first.positions.tobytes() == second.positions.tobytes()
    assert np.all(first.attributes["w"] == 1.0)
    out = first.to_point_cloud()
    assert len(out) == len(first.positions)


def test_fill_rejects_bad_operator_and_unknown_options():
    points, normals, _ = _plane_with_hole()
    with pytest.raises(ValueError, match="operator"):
        mend.fill_holes(points, normals, operator="sobel")
    with pytest.raises(ValueError, match="no_such_option"):
        mend.fill_holes(points, normals, no_such_option=1)
    with pytest.raises(ValueError, match="99"):
        mend.fill_holes(points, normals, holes=[99])
    for bad in (-1, 2**31, 2**32):  # outside int32: refused with the range, never wrapped
        with pytest.raises(ValueError, match="from 0 to 2147483647"):
            mend.fill_holes(points, normals, holes=[bad])


def _bumpy_plane_with_hole(radius=9.0, side=80, seed=11):
    """A plane with random Gaussian bumps (sigma 1.5, height 0.8 spacings) and a round hole."""
    rng = np.random.default_rng(seed)
    grid = np.stack(np.meshgrid(np.arange(side), np.arange(side), indexing="ij"), -1).reshape(-1, 2).astype(np.float64)
    grid += rng.uniform(-0.15, 0.15, grid.shape)
    grid -= (side - 1) / 2.0
    centers = rng.uniform(-side / 2.0, side / 2.0, (side * side // 40, 2))
    z = np.zeros(len(grid))
    for c in centers:
        z += 0.8 * np.exp(-((grid - c) ** 2).sum(1) / (2 * 1.5 ** 2))
    points = np.column_stack([grid, z]).astype(np.float32)
    keep = np.hypot(points[:, 0], points[:, 1]) > radius
    return points[keep], centers, radius


def _plane_roughness(points, inner, outer):
    """RMS residual of z-quadrics over 5-spacing discs centred at inner <= r <= outer."""
    from scipy.spatial import cKDTree

    tree = cKDTree(points[:, :2])
    rng = np.random.default_rng(0)
    residuals = []
    while len(residuals) < 40:
        q = rng.uniform(-outer, outer, 2)
        if not inner <= np.hypot(*q) <= outer:
            continue
        near = points[tree.query_ball_point(q, 5.0)]
        if len(near) < 20:
            continue
        x, y = near[:, 0] - q[0], near[:, 1] - q[1]
        a = np.column_stack([x * x, x * y, y * y, x, y, np.ones_like(x)])
        coeff, *_ = np.linalg.lstsq(a, near[:, 2], rcond=None)
        residuals.append(np.sqrt(np.mean((a @ coeff - near[:, 2]) ** 2)))
    return float(np.mean(residuals))


@pytest.mark.parametrize("operator", ["trilateral", "laplacian"])
def test_fill_with_detail_keeps_input_and_adds_relief(operator):
    points, _, radius = _bumpy_plane_with_hole()
    n = len(points)
    first = mend.fill_holes(points, detail=True, operator=operator, seed=4)
    second = mend.fill_holes(points, detail=True, operator=operator, seed=4)
    smooth = mend.fill_holes(points, detail=False, seed=4)
    assert first.added > 0
    # Input rows bit-identical with detail on; same seed, same output.
    assert first.positions[:n].tobytes() == points.tobytes()
    assert first.positions.tobytes() == second.positions.tobytes()
    assert first.detail.tobytes() == second.detail.tobytes()
    assert first.detail.dtype == np.float32 and first.detail.shape == (len(first.positions),)
    assert np.any(first.detail[:n] != 0) and np.any(first.detail[n:] != 0)
    assert np.all(np.isfinite(first.normals)) and np.allclose(np.linalg.norm(first.normals[n:], axis=1), 1, atol=1e-4)
    assert np.all(first.normals[n:, 2] > 0.3)  # re-estimated, still oriented like the surface
    assert "detail synthesis" in first.timings and "detail optimisation (sum over holes)" in first.timings
    hole = first.holes[0]
    assert hole["detail"] and hole["detail_error"] == "" and hole["detail_iterations"] >= 1
    assert hole["detail_energy_end"] <= hole["detail_energy_start"]
    # Relief inside the hole: the smooth patch is flat, the detailed one about as rough as the scan.
    inner = radius - 4.0
    scan = _plane_roughness(points, radius + 5.0, radius + 25.0)
    flat = _plane_roughness(smooth.positions, 0.0, inner)
    detailed = _plane_roughness(first.positions, 0.0, inner)
    print(f"[{operator}] roughness: scan {scan:.3f}, smooth fill {flat:.3f}, detailed fill {detailed:.3f}")
    assert detailed > 1.5 * flat  # relief only: the low-pass removal keeps ~0.6-0.75 of it
    assert 0.4 * scan < detailed < 1.6 * scan
    # Another seed, another relief.
    other = mend.fill_holes(points, detail=True, operator=operator, seed=5)
    assert other.positions[n:].tobytes() != first.positions[n:].tobytes()


def test_fill_size_limits_select_nothing():
    points, normals, _ = _plane_with_hole()
    result = mend.fill_holes(points, normals, max_diameter=1.0)
    assert result.added == 0
    assert result.positions.tobytes() == points.tobytes()
    assert np.all(result.detail == 0)


def test_every_option_reaches_the_library_and_is_checked():
    """Each option of the registry changes what the fill does away from its default (or, for
    those that only act on another input, is accepted), and a value out of range is refused
    with the option's name, value and range before any work."""
    points, _, _ = _bumpy_plane_with_hole()
    n = len(points)
    base = mend.fill_holes(points, detail=True, seed=4)
    for options in ({"detail_k": 12}, {"base_k": 100}, {"grid_resolution": 5}, {"coarse_cluster_scale": 0.0},
                    {"cluster_scale": 3.0}, {"constraint_weight": 1.0}, {"max_source_grids": 500},
                    {"shape_regularization": 0.0}, {"finest_support": 12.0}, {"voxel_size": 0.4}, {"disk_packing": 0.7},
                    {"base_offset": 6.0}, {"operator": "laplacian"}, {"seed": 5}):
        other = mend.fill_holes(points, **{"detail": True, "seed": 4, **options})
        assert other.positions[n:].tobytes() != base.positions[n:].tobytes(), options
    assert 0.0 <= base.holes[0]["detail_amplitude_scale"] <= 1.0
    for name, bad, pattern in (("detail_k", 10**9, r"detail_k must be a whole number in \[4, 64\], got 1000000000"),
                               ("voxel_size", float("nan"), r"voxel_size must be \[0.1, 2\] spacings, got nan"),
                               ("seed", -1, "seed must be"), ("grid_resolution", 5.5, "grid_resolution must be a whole"),
                               ("operator", "sobel", "operator must be trilateral or laplacian, got 'sobel'"),
                               ("detail", "yes please", "detail must be on or off"),
                               ("base_offset", "wide", "base_offset expects a number")):
        with pytest.raises(ValueError, match=pattern):
            mend.fill_holes(points, **{name: bad})
    with pytest.raises(ValueError, match="base_k must exceed detail_k"):
        mend.fill_holes(points, detail_k=32, base_k=30)


def test_the_options_are_the_registry():
    assert list(mend.OPTIONS) == [raw["name"] for raw in mend._native.options()]
    threshold = mend.OPTIONS["threshold"]
    assert (threshold.default, threshold.minimum, threshold.maximum, threshold.scope) == (0.45, 0.0, 1.0, "detect")
    assert mend.OPTIONS["operator"].choices == ("trilateral", "laplacian")
    assert 25 <= len(mend.OPTIONS) <= 32
    for option in mend.OPTIONS.values():
        assert option.help and option.help[0].isupper() and not option.help.endswith(".")
        assert option.name in mend.fill_holes.__doc__ and option.help in mend.fill_holes.__doc__
        assert (option.name in mend.detect_holes.__doc__) == option.detection
    mend.check_options({"threshold": 0.5, "detail": False})
    with pytest.raises(ValueError, match="'detail' is an option of the fill"):
        mend.check_options({"detail": False}, "detect")


def test_detail_on_every_point_fills_only_the_attribute(tmp_path):
    # The scan's whole detail texture on request: the geometry stays the default's bit for bit,
    # the holes' regions keep their values, the rest of the scan (0 by default) gets the
    # operator's. Through the API and the CLI (--detail-on-every-point).
    import os
    import subprocess
    from pathlib import Path

    points, _, _ = _bumpy_plane_with_hole(side=160)  # larger than the detail stage's region
    n = len(points)
    base = mend.fill_holes(points, seed=4)
    full = mend.fill_holes(points, seed=4, detail_on_every_point=True)
    assert full.positions.tobytes() == base.positions.tobytes()
    assert full.normals.tobytes() == base.normals.tobytes()
    known = base.detail != 0
    assert np.array_equal(full.detail[known], base.detail[known])
    assert np.mean(base.detail[:n] == 0) > 0.5
    assert np.mean(full.detail[:n] != 0) > 0.99
    assert any(name == "detail texture (every point)" for name in full.timings)

    cli = Path(os.environ.get("MEND_CLI", Path(__file__).resolve().parents[2] / "build" / "bin" / "mend"))
    if not cli.exists():
        pytest.skip(f"no CLI at {cli}")
    source, target = tmp_path / "in.ply", tmp_path / "out.ply"
    mend.write_ply(source, mend.PointCloud(positions=points))
    run = subprocess.run([str(cli), "fill", str(source), "-o", str(target), "--seed", "4", "--detail-on-every-point", "-q"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    written = mend.read_ply(target)
    detail = np.asarray(written.attributes["detail"]).reshape(-1)
    assert len(detail) == len(written.positions) > n and np.mean(detail[:n] != 0) > 0.99
