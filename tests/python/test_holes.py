"""mend.detect_holes / select_holes on procedural clouds with holes cut at known places."""

import os
import threading

import numpy as np
import pytest

import mend


def jittered_plane(width, height, spacing=1.0, jitter=0.3, seed=0):
    """A jittered grid on z = 0 (irregular enough to be a scan, fast to make)."""
    rng = np.random.default_rng(seed)
    xs, ys = np.meshgrid(np.arange(0, width, spacing), np.arange(0, height, spacing))
    points = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], axis=1)
    points[:, :2] += rng.uniform(-jitter, jitter, (len(points), 2)) * spacing
    return points.astype(np.float32)


def cut_discs(points, discs):
    """Removes the points within (centre_x, centre_y, radius) discs."""
    keep = np.ones(len(points), bool)
    for x, y, r in discs:
        keep &= np.hypot(points[:, 0] - x, points[:, 1] - y) >= r
    return np.ascontiguousarray(points[keep])


def up_normals(points):
    normals = np.zeros_like(points)
    normals[:, 2] = 1.0
    return normals


DISCS = [(15.0, 15.0, 5.0), (42.0, 20.0, 8.0)]


@pytest.fixture(scope="module")
def plane_with_holes():
    points = cut_discs(jittered_plane(60, 40, seed=1), DISCS)
    return points, mend.detect_holes(points, up_normals(points))


def test_finds_each_hole_once_and_the_border(plane_with_holes):
    points, detection = plane_with_holes
    assert isinstance(detection, mend.HoleDetection)
    assert [loop.kind for loop in detection.loops].count("border") == 1
    holes = detection.holes
    assert len(holes) == len(DISCS)
    for x, y, r in DISCS:
        matching = [
            loop for loop in holes
            if np.hypot(*(np.asarray(loop.centroid[:2]) - (x, y))) < r / 2
        ]
        assert len(matching) == 1
        rim = points[matching[0].points]
        off_rim = np.abs(np.hypot(rim[:, 0] - x, rim[:, 1] - y) - r)
        assert np.quantile(off_rim, 0.95) <= 1.5 * detection.spacing
        assert matching[0].diameter == pytest.approx(2 * r, rel=0.2)
        assert matching[0].area == pytest.approx(np.pi * r * r, rel=0.3)
        assert matching[0].perimeter == pytest.approx(2 * np.pi * r, rel=0.2)


@pytest.mark.parametrize("seed", [11, 12, 13, 14, 15, 16])
def test_finds_each_hole_once_on_several_samplings(seed):
    """The same holes on six random samplings: each found once, its loop on the rim."""
    points = cut_discs(jittered_plane(60, 40, seed=seed), DISCS)
    detection = mend.detect_holes(points, up_normals(points))
    assert len(detection.borders) == 1
    assert len(detection.holes) == len(DISCS)
    for x, y, r in DISCS:
        matching = [
            loop for loop in detection.holes
            if np.hypot(*(np.asarray(loop.centroid[:2]) - (x, y))) < r / 2
        ]
        assert len(matching) == 1
        rim = points[matching[0].points]
        off_rim = np.abs(np.hypot(rim[:, 0] - x, rim[:, 1] - y) - r)
        # Within 1.5 grid pitches (the rows are a pitch apart; a jittered grid's mean
        # nearest-neighbour distance, detection.spacing, is only ~0.77 of it).
        assert off_rim.max() <= 1.5


def test_per_point_outputs(plane_with_holes):
    points, detection = plane_with_holes
    assert detection.boundary_probability.dtype == np.float32
    assert detection.boundary_probability.shape == (len(points),)
    assert detection.hole_id.dtype == np.int32
    assert detection.hole_id.shape == (len(points),)
    assert 0.0 <= detection.boundary_probability.min() <= detection.boundary_probability.max() <= 1.0
    for loop in detection.loops:
        assert loop.points.dtype == np.int32
        assert np.all(detection.hole_id[loop.points] == loop.id)
    tagged = np.count_nonzero(detection.hole_id >= 0)
    assert tagged == sum(len(loop.points) for loop in detection.loops)
    assert detection.spacing == pytest.approx(mend.mean_spacing(points))


def test_select_holes(plane_with_holes):
    points, detection = plane_with_holes
    small, big = sorted(detection.holes, key=lambda loop: loop.diameter)
    assert mend.select_holes(detection) == sorted([small, big], key=lambda loop: loop.id)
    assert mend.select_holes(detection, min_diameter=12.0) == [big]
    assert mend.select_holes(detection, max_diameter=12.0) == [small]
    assert mend.select_holes(detection, kinds=("border",)) == detection.borders
    twelve = 12.0 / detection.spacing
    assert mend.select_holes(detection, min_diameter=twelve, in_spacings=True) == [big]
    assert mend.select_holes(detection, min_points=len(big.points) + 1) == []
    # A point one spacing outside the small hole's rim picks it; a far point picks nothing.
    near_small = int(np.argmin(np.hypot(points[:, 0] - 15.0, points[:, 1] - 21.0)))
    assert mend.select_holes(detection, touching=[near_small]) == [small]
    far = int(np.argmin(np.hypot(points[:, 0] - 30.0, points[:, 1] - 35.0)))
    assert mend.select_holes(detection, touching=[far]) == []
    with pytest.raises(ValueError):
        mend.select_holes(detection, touching=[len(points)])
    with pytest.raises(ValueError):
        mend.select_holes(detection, kinds=("crater",))


def test_closed_sphere_has_no_loops():
    rng = np.random.default_rng(3)
    n = 8000
    i = np.arange(n) + 0.5
    z = 1 - 2 * i / n
    phi = np.pi * (3 - np.sqrt(5)) * i
    r = np.sqrt(1 - z * z)
    points = np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)
    points += rng.normal(0, 0.002, points.shape)
    points = (points / np.linalg.norm(points, axis=1, keepdims=True)).astype(np.float32)
    detection = mend.detect_holes(points, points.copy())
    assert detection.loops == []
    assert np.all(detection.hole_id == -1)


def test_estimates_normals_when_missing():
    points = cut_discs(jittered_plane(40, 40, seed=4), [(20.0, 20.0, 6.0)])
    detection = mend.detect_holes(points)
    assert detection.normals_estimated
    assert len(detection.holes) == 1 and len(detection.borders) == 1


def test_validation():
    points = jittered_plane(10, 10)
    with pytest.raises(ValueError, match="shape"):
        mend.detect_holes(points[:, :2])
    bad = points.copy()
    bad[5, 1] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        mend.detect_holes(bad)
    with pytest.raises(ValueError, match="at least"):
        mend.detect_holes(points[:10])
    with pytest.raises(ValueError, match="rows"):
        mend.detect_holes(points, up_normals(points)[:-1])
    with pytest.raises(ValueError, match="threshold"):
        mend.detect_holes(points, threshold=1.5)
    # float64 and Fortran-ordered input is converted, not refused.
    detection = mend.detect_holes(np.asfortranarray(points.astype(np.float64)))
    assert detection.boundary_probability.shape == (len(points),)


def test_progress_and_cancel():
    points = cut_discs(jittered_plane(60, 60, seed=5), [(30.0, 30.0, 6.0)])
    progress = mend.Progress()
    mend.detect_holes(points, up_normals(points), progress=progress)
    assert progress.stages_started >= 4
    cancelled = mend.Progress()
    cancelled.cancel()
    with pytest.raises(mend.Cancelled):
        mend.detect_holes(points, up_normals(points), progress=cancelled)


def test_releases_the_gil():
    points = cut_discs(jittered_plane(300, 300, seed=6), [(150.0, 150.0, 10.0)])
    normals = up_normals(points)
    ticks = []
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks.append(1)
            done.wait(0.001)

    counter = threading.Thread(target=count)
    counter.start()
    try:
        mend.detect_holes(points, normals)
    finally:
        done.set()
        counter.join()
    assert len(ticks) > 5


@pytest.mark.parametrize("option, bad", [("threshold", 1.5), ("link_radius", 0.0), ("boundary_k", 2), ("normal_k", 10**9),
                                         ("min_regularity", float("nan"))])
def test_detection_options_are_checked(plane_with_holes, option, bad):
    points, _ = plane_with_holes
    with pytest.raises(ValueError, match=f"{option} must be"):
        mend.detect_holes(points, up_normals(points), **{option: bad})


def test_detection_takes_only_its_options(plane_with_holes):
    points, _ = plane_with_holes
    with pytest.raises(ValueError, match="'detail' is an option of the fill"):
        mend.detect_holes(points, up_normals(points), detail=False)
    with pytest.raises(ValueError, match="unknown option 'gate_radius'"):
        mend.detect_holes(points, up_normals(points), gate_radius=6.0)


def test_detection_options_reach_the_library(plane_with_holes):
    # A higher threshold or a shorter link radius changes the loops; normal_k changes the
    # estimated normals, hence the boundary probabilities, when no normals are given.
    points, base = plane_with_holes
    strict = mend.detect_holes(points, up_normals(points), threshold=0.8)
    assert [len(l.points) for l in strict.loops] != [len(l.points) for l in base.loops]
    curved = points.copy()
    curved[:, 2] = 0.02 * (curved[:, 0] - 30.0) ** 2  # on a flat sheet every k gives the same normal
    few = mend.detect_holes(curved, None, normal_k=5)
    many = mend.detect_holes(curved, None, normal_k=40)
    assert not np.array_equal(few.boundary_probability, many.boundary_probability)
    assert all(mend.OPTIONS[name].detection for name in ("threshold", "boundary_k", "link_radius", "normal_k"))


BUNNY = "/usr/share/glmark2/models/bunny.obj"


@pytest.mark.skipif(not os.path.exists(BUNNY), reason="glmark2 bunny not installed")
def test_random_subsample_of_a_scan_is_detected_on_a_blue_noise_subset():
    """A random quarter of the bunny scan is white-noise-like (regularity 0.56; the scan 0.78):
    on every point its random gaps take the loops' places and two of the three cut holes are
    missed; on the blue-noise subset all three are found, among no more loops than the full scan
    has."""
    cloud, _ = mend.read_obj(BUNNY)
    points = np.asarray(cloud.positions, dtype=np.float64)
    diagonal = np.linalg.norm(points.max(0) - points.min(0))
    centers = points[[1000, 20000, 30000]]
    keep = np.ones(len(points), bool)
    for center in centers:
        keep &= np.linalg.norm(points - center, axis=1) > 0.05 * diagonal
    full = mend.detect_holes(points[keep].astype(np.float32))
    assert full.subset_rows.size == 0 and full.sampling_regularity > 0.72
    rng = np.random.default_rng(5)
    quarter = points[keep & (rng.uniform(size=len(points)) < 0.25)].astype(np.float32)

    def found_cuts(detection):
        return sum(any(np.linalg.norm(np.subtract(loop.centroid, center)) < 0.03 * diagonal for loop in detection.holes)
                   for center in centers)

    result = mend.detect_holes(quarter)
    assert 0.5 < result.sampling_regularity < 0.62
    assert 0.3 * len(quarter) < result.subset_rows.size < 0.8 * len(quarter)
    assert found_cuts(result) == 3
    assert len(result.loops) <= len(full.loops)
    every_point = mend.detect_holes(quarter, min_regularity=0.0)
    assert every_point.subset_rows.size == 0
    assert found_cuts(every_point) < 3  # measured: 1 of the 3, among 8 loops (the subset: 3 among 7)


def test_fill_of_a_white_noise_sheet_reports_the_subset_and_fills_the_hole():
    rng = np.random.default_rng(11)
    points = np.column_stack([rng.uniform(0, 2, 6000), rng.uniform(0, 2, 6000), np.zeros(6000)])
    points = points[np.linalg.norm(points[:, :2] - 1.0, axis=1) > 0.3].astype(np.float32)
    normals = np.tile(np.float32([0, 0, 1]), (len(points), 1))
    result = mend.fill_holes(points, normals, detail=False)
    n = len(points)
    assert result.sampling_regularity < 0.6 and 0.3 * n < result.detection_rows < 0.8 * n
    assert np.array_equal(result.positions[:n], points)  # every input row kept, unmoved
    new = result.positions[n:]
    assert len(result.holes) == 1 and len(new) > 0
    assert np.abs(new[:, 2]).max() < 0.02  # on the plane (sample spacing 0.026)
    # In the hole (radius 0.3; sample spacing 1 / sqrt(1500) = 0.026), at the sampling's density:
    # measured 362 points for the 424 of the removed area, 13 in white-noise gaps beyond the rim
    # (the farthest 0.087 out).
    from_center = np.linalg.norm(new[:, :2] - 1.0, axis=1)
    assert np.percentile(from_center, 99) < 0.3 + 2 * 0.026 and from_center.max() < 0.3 + 4 * 0.026
    assert 0.8 * 424 < len(new) < 1.2 * 424
    # On every point the loops are gaps elsewhere (measured: 3 patches, 146 points, 134 outside).
    every_point = mend.fill_holes(points, normals, detail=False, min_regularity=0.0)
    assert every_point.detection_rows == n
    outside = np.linalg.norm(every_point.positions[n:, :2] - 1.0, axis=1) > 0.3
    assert outside.mean() > 0.5
