"""Meshes in, meshes out: mend.fill_mesh_holes and `mend fill`/`mend detect` on meshes with
holes cut as faces. Checks the filled mesh itself: every edge in two triangles running it
opposite ways, the input's rows and faces as they came, well-shaped patch triangles."""

import os
import subprocess
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

import mend

REPO = Path(__file__).resolve().parents[2]
CLI = Path(os.environ.get("MEND_CLI", REPO / "build" / "bin" / "mend"))
needs_cli = pytest.mark.skipif(not CLI.exists(), reason=f"{CLI} not built")


def torus(u=96, v=48, big=1.0, small=0.4):
    a, b = np.meshgrid(np.arange(u) * 2 * np.pi / u, np.arange(v) * 2 * np.pi / v, indexing="ij")
    positions = np.stack([(big + small * np.cos(b)) * np.cos(a), (big + small * np.cos(b)) * np.sin(a),
                          small * np.sin(b)], axis=-1).reshape(-1, 3).astype(np.float32)
    i, j = np.meshgrid(np.arange(u), np.arange(v), indexing="ij")
    at = lambda i, j: (i % u) * v + (j % v)  # noqa: E731
    quads = np.stack([at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)], axis=-1).reshape(-1, 4)
    faces = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]]).astype(np.int32)
    return positions, faces


def cut(positions, faces, centres, radius):
    """The mesh without the faces that have a vertex within radius of a centre, and without the
    vertices no face uses any more."""
    near = np.min(np.linalg.norm(positions[:, None, :] - np.asarray(centres)[None], axis=2), axis=1) < radius
    kept = faces[~near[faces].any(axis=1)]
    used = np.unique(kept)
    renumber = -np.ones(len(positions), np.int64)
    renumber[used] = np.arange(len(used))
    return np.ascontiguousarray(positions[used]), renumber[kept].astype(np.int32)


def edge_uses(faces):
    directed = Counter()
    for a, b, c in faces:
        for e in ((a, b), (b, c), (c, a)):
            directed[(int(e[0]), int(e[1]))] += 1
    return directed


def expect_closed_and_oriented(faces):
    """Every directed edge once, and its reverse once: closed, manifold, consistently oriented."""
    directed = edge_uses(faces)
    assert max(directed.values()) == 1
    open_edges = [e for e in directed if (e[1], e[0]) not in directed]
    assert open_edges == []


@pytest.fixture(scope="module")
def cut_torus():
    positions, faces = torus()
    return cut(positions, faces, [[1.4, 0, 0], [-1.0, 0, 0.4]], 0.3)


def test_fill_mesh_holes_closes_the_holes_with_oriented_well_shaped_faces(cut_torus):
    positions, faces = cut_torus
    colour = (np.arange(len(positions)) % 251).astype(np.uint8)
    result = mend.fill_mesh_holes(positions, faces, attributes={"red": colour}, detail=False)
    assert result.input_mesh["boundary_edges"] > 0 and result.input_mesh["non_manifold_edges"] == 0
    assert len(result.stitched) == 2
    assert result.faces.dtype == np.int32 and result.faces.shape[1] == 3
    assert result.faces.max() < len(result.positions) and result.added > 0
    expect_closed_and_oriented(np.concatenate([faces, result.faces]))
    assert result.output_mesh["boundary_edges"] == 0 and result.output_mesh["non_manifold_edges"] == 0
    for hole in result.stitched:
        assert hole["open_edges"] == 0 and hole["crossing"] == 0 and hole["error"] == ""
        assert hole["min_angle"] >= 10 and hole["median_angle"] >= 40
    # The input's rows as they came; new vertices on the torus, with a colour from the input.
    assert np.array_equal(result.positions[: len(positions)], positions)
    assert np.array_equal(result.attributes["red"][: len(positions)], colour)
    new = result.positions[len(positions):].astype(np.float64)
    ring = np.hypot(new[:, 0], new[:, 1]) - 1.0
    assert np.abs(np.hypot(ring, new[:, 2]) - 0.4).max() < 0.02
    assert np.all(result.filled[len(positions):] == 1) and np.all(result.hole_id[len(positions):] >= 0)
    # Every new face uses at least one new vertex or closes a loop: none repeats an input face.
    inputs = {tuple(sorted(f)) for f in faces.tolist()}
    assert not any(tuple(sorted(f)) in inputs for f in result.faces.tolist())
    # The stage table has the mesh's own stages after the fill's, each timed.
    names = list(result.timings)
    assert names[-2:] == ["stitch", "mesh checks"] and "smooth completion" in names
    assert all(result.timings[name] >= 0 for name in names[-2:])


def test_fill_mesh_holes_takes_the_hole_choice(cut_torus):
    positions, faces = cut_torus
    result = mend.fill_mesh_holes(positions, faces, holes=[1], detail=False)
    assert [hole["id"] for hole in result.stitched] == [1]
    # Hole 0 is left open, with all its edges.
    assert result.output_mesh["boundary_edges"] == result.input_mesh["boundary_edges"] - result.holes[0]["rim_points"]
    assert [item["id"] for item in result.left_open] == [0]


def test_fill_mesh_holes_refuses_bad_faces(cut_torus):
    positions, faces = cut_torus
    with pytest.raises(ValueError, match="faces"):
        mend.fill_mesh_holes(positions, faces[:, :2])
    with pytest.raises(ValueError, match="outside"):
        mend.fill_mesh_holes(positions, np.array([[0, 1, len(positions)]]))


def test_defects_are_reported_not_fatal(cut_torus):
    positions, faces = cut_torus
    extra = np.concatenate([faces, faces[:1], [[faces[1, 0], faces[1, 0], faces[1, 1]]]]).astype(np.int32)
    result = mend.fill_mesh_holes(positions, extra, detail=False)
    assert result.input_mesh["duplicate_triangles"] == 1 and result.input_mesh["degenerate_triangles"] == 1
    assert result.output_mesh["boundary_edges"] == 0


def write_obj(path, positions, faces, header="# a cut torus\n"):
    with open(path, "w") as out:
        out.write(header)
        for p in positions:
            out.write("v %.7g %.7g %.7g\n" % tuple(p))
        out.write("g body\n")
        for f in faces:
            out.write("f %d %d %d\n" % tuple(f + 1))


def read_obj_lines(text):
    vertices = [[float(x) for x in line.split()[1:4]] for line in text.splitlines() if line.startswith("v ")]
    faces = [[int(x.split("/")[0]) - 1 for x in line.split()[1:]] for line in text.splitlines()
             if line.startswith("f ")]
    return np.array(vertices), np.array(faces)


@needs_cli
def test_cli_fills_an_obj_keeping_the_file_and_appending(tmp_path, cut_torus):
    positions, faces = cut_torus
    source, target = tmp_path / "cut.obj", tmp_path / "filled.obj"
    write_obj(source, positions, faces)
    run = subprocess.run([str(CLI), "fill", str(source), "-o", str(target), "-q"], capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stderr
    assert "filled mesh:" in run.stdout and "0 boundary edges" in run.stdout.split("filled mesh:")[1]
    before, after = source.read_text(), target.read_text()
    assert after.startswith(before)
    vertices, all_faces = read_obj_lines(after)
    assert len(vertices) > len(positions) and len(all_faces) > len(faces)
    assert np.array_equal(all_faces[: len(faces)], faces)
    expect_closed_and_oriented(all_faces)


@needs_cli
def test_cli_fills_a_ply_mesh_keeping_faces_and_their_properties(tmp_path, cut_torus):
    positions, faces = cut_torus
    source, target = tmp_path / "cut.ply", tmp_path / "filled.ply"
    with open(source, "w") as out:
        out.write("ply\nformat ascii 1.0\ncomment cut\nelement vertex %d\nproperty float x\nproperty float y\n"
                  "property float z\nproperty uchar red\nelement face %d\nproperty list uchar int vertex_indices\n"
                  "property uchar flag\nend_header\n" % (len(positions), len(faces)))
        for i, p in enumerate(positions):
            out.write("%.9g %.9g %.9g %d\n" % (p[0], p[1], p[2], i % 256))
        for f in faces:
            out.write("3 %d %d %d 7\n" % tuple(f))
    run = subprocess.run([str(CLI), "fill", str(source), "-o", str(target), "-q", "--detail", "off"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    lines = target.read_text().splitlines()
    end = lines.index("end_header")
    header = lines[:end]
    vertex_count = int(next(line for line in header if line.startswith("element vertex")).split()[2])
    face_count = int(next(line for line in header if line.startswith("element face")).split()[2])
    assert "property list uchar int vertex_indices" in header and "property uchar flag" in header
    names = [line.split()[-1] for line in header[header.index(next(h for h in header if h.startswith("element vertex"))) + 1:]
             if line.startswith("property") and "list" not in line]
    rows = [line.split() for line in lines[end + 1: end + 1 + vertex_count]]
    assert vertex_count > len(positions)
    red = names.index("red")
    assert [int(r[red]) for r in rows[: len(positions)]] == [i % 256 for i in range(len(positions))]
    face_rows = [list(map(int, line.split())) for line in lines[end + 1 + vertex_count:]]
    assert len(face_rows) == face_count > len(faces)
    assert all(row[0] == 3 and row[4] == 7 for row in face_rows)
    all_faces = np.array([row[1:4] for row in face_rows])
    assert np.array_equal(all_faces[: len(faces)], faces)
    expect_closed_and_oriented(all_faces)


@needs_cli
def test_cli_detect_reports_mesh_loops(tmp_path, cut_torus):
    positions, faces = cut_torus
    source = tmp_path / "cut.obj"
    write_obj(source, positions, faces)
    run = subprocess.run([str(CLI), "detect", str(source), "-o", str(tmp_path / "holes.ply")], capture_output=True,
                         text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert "mesh:" in run.stdout and "2 hole(s), 0 border(s)" in run.stdout
    cloud = mend.read_ply(tmp_path / "holes.ply")
    assert set(np.unique(cloud.attributes["hole_id"])) == {-1, 0, 1}
    refused = subprocess.run([str(CLI), "fill", str(source), "-o", str(tmp_path / "filled.ply")],
                             capture_output=True, text=True, timeout=300)
    assert refused.returncode == 2 and "own format" in refused.stderr


def test_detect_mesh_holes_then_fill_the_chosen_one(cut_torus):
    positions, faces = cut_torus
    detection = mend.detect_mesh_holes(positions, faces)
    assert [loop.kind for loop in detection.loops] == ["hole", "hole"]
    assert detection.mesh["boundary_edges"] == sum(len(loop.points) for loop in detection.loops)
    assert detection.closure > 0.5
    rim = np.concatenate([loop.points for loop in detection.loops])
    assert np.all(detection.boundary_probability[rim] == 1) and detection.boundary_probability.sum() == len(rim)
    result = mend.fill_mesh_holes(positions, faces, detection=detection, holes=[0], detail=False)
    assert [hole["id"] for hole in result.stitched] == [0]
    assert result.output_mesh["boundary_edges"] == len(detection.loops[1].points)
    with pytest.raises(ValueError, match="detect_mesh_holes"):
        mend.fill_mesh_holes(positions, faces, detection=mend.detect_holes(positions))


def benchmark_cut(name, radius, count, seed):
    """The mesh benchmark's cut of one of its models (holes cut as faces); skips when the
    model's file is not installed."""
    sys.path.insert(0, str(REPO / "bench"))
    pytest.importorskip("scipy")
    from mendbench import holes, mesh as bench_mesh, meshcut  # noqa: PLC0415

    try:
        model = bench_mesh.load(name)
    except OSError as exc:
        pytest.skip(f"the benchmark's {name} is not installed: {exc}")
    return meshcut.make_mesh_cut(model, radius, count, seed, holes.edge_graph(model.vertices, model.faces))


def crossing_patch_faces(mc, result):
    """The filled mesh's faces and the new ones among them that cross another face (the
    benchmark's own test, independent of the library's)."""
    from mendbench import meshmetrics  # noqa: PLC0415

    faces = np.concatenate([np.asarray(mc.faces, np.int64), np.asarray(result.faces, np.int64).reshape(-1, 3)])
    new = np.arange(len(mc.faces), len(faces))
    return faces, new[meshmetrics.crossing_faces(np.asarray(result.positions), faces, new)]


def test_a_cut_hole_along_a_non_manifold_seam_is_closed():
    # The glmark2 horse has 24 edges of three faces. Its r = 0.1 holes of seed 1 (three holes,
    # the mesh benchmark's case) put one rim along three of them: the rim's 41 boundary edges
    # were an open chain and the hole stayed open. Closed along the seam, it is filled. The two
    # patch faces on the seam's middle edges pass through the input face that spans the seam's
    # ends (the defect itself: a pocket of faces on three sides of the seam); no other patch
    # face crosses the mesh.
    mc = benchmark_cut("horse", 0.1, 3, 1)
    assert [len(loops) for loops in mc.hole_loops] == [1, 1, 0]  # the third rim is no closed loop of edges
    # the benchmark still gives that rim's edges their hole (41 edges, 42 vertices)
    assert [len(v) for v in mc.hole_vertices(3)] == [43, 12, 42]
    detection = mend.detect_mesh_holes(mc.positions, mc.faces)
    assert detection.mesh["chains_closed_along_seams"] == 1 and detection.mesh["open_chains"] == 0
    assert len(detection.loops) == 3 and all(lp.kind == "hole" for lp in detection.loops)
    result = mend.fill_mesh_holes(mc.positions, mc.faces, detection=detection, detail=False)
    assert result.output_mesh["boundary_edges"] == 0
    assert [s["open_edges"] for s in result.stitched] == [0, 0, 0]
    assert sorted(s["crossing"] for s in result.stitched) == [0, 0, 2]
    faces, crossing = crossing_patch_faces(mc, result)
    assert len(crossing) == 2
    # both stand on the seam: two of their corners are vertices of the input's non-manifold edges
    uses = Counter(tuple(sorted((int(a), int(b)))) for f in np.asarray(mc.faces)
                   for a, b in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0])))
    seam = {v for edge, count in uses.items() if count >= 3 for v in edge}
    assert all(sum(int(v) in seam for v in faces[f]) == 2 for f in crossing)


def test_a_chord_over_the_rim_at_a_reflex_corner_is_flipped_into_the_hole():
    # The 502-vertex knight with three r = 0.05 holes (seed 3, the mesh benchmark's case), filled
    # with detail: a patch triangle on the chord between two loop vertices either side of a
    # reflex rim corner lay over the mesh's rim triangles, and no stitch without the new points
    # of crossing triangles got rid of it (3 crossing triangles in the second hole's patch).
    # Flipping the chord to the new vertex across it brings the pair into the hole: no patch
    # face crosses the mesh, and the triangles stay well shaped (smallest angle 19.1 degrees).
    mc = benchmark_cut("decimated-knight", 0.05, 3, 3)
    result = mend.fill_mesh_holes(mc.positions, mc.faces, detail=True)
    assert len(result.stitched) == 3
    assert [s["crossing"] for s in result.stitched] == [0, 0, 0]
    assert [s["open_edges"] for s in result.stitched] == [0, 0, 0]
    assert min(s["min_angle"] for s in result.stitched) >= 15.0
    assert len(crossing_patch_faces(mc, result)[1]) == 0
