"""The bad-input corpus shared by tests/python/test_bad_input.py (CLI + Python API) and
tests/blender/test_bad_input.py (add-on). docs/robustness.md lists each case with the
behaviour it must produce; EXPECTED below is that table in code.

Each cloud case is a function returning a dict: positions (N, 3) float32, normals or None,
attributes (name -> column), faces (list of index triples, optional). Each file case returns
the raw bytes of a PLY file.
"""

from __future__ import annotations

import struct

import numpy as np


def _sphere(n=3000, radius=1.0):
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    r = np.sqrt(1.0 - z * z)
    phi = np.pi * (1.0 + 5.0 ** 0.5) * i
    unit = np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)
    return (unit * radius).astype(np.float32), unit.astype(np.float32)


def _colour(positions):
    return {"intensity": (np.arange(len(positions)) % 251).astype(np.uint8)}


def _cloud(positions, normals=None, **extra):
    positions = np.ascontiguousarray(positions, dtype=np.float32)
    if normals is not None:
        normals = np.ascontiguousarray(normals, dtype=np.float32)
    return dict(positions=positions, normals=normals, attributes=_colour(positions), **extra)


def _grid(nx=40, ny=40, step=0.05):
    x, y = np.meshgrid(np.arange(nx) * step, np.arange(ny) * step, indexing="ij")
    return np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1).astype(np.float32)


def sphere_with_hole():
    p, n = _sphere()
    keep = p[:, 2] < 0.8
    return _cloud(p[keep], n[keep])


# --------------------------------------------------------------------------- cloud cases


def empty():
    return _cloud(np.zeros((0, 3), np.float32))


def one_point():
    return _cloud(np.array([[0.5, 0.25, 1.0]], np.float32))


def ten_points():
    return _cloud(np.random.default_rng(1).normal(size=(10, 3)).astype(np.float32))


def collinear():
    t = np.linspace(0.0, 2.0, 200, dtype=np.float32)
    return _cloud(np.stack([t, 0.5 * t, -t], axis=1))


def coplanar():
    """A flat square sheet without a hole: its outer edge is a border, nothing is filled."""
    return _cloud(_grid())


def coplanar_with_hole():
    p = _grid()
    center = p[:, :2].mean(axis=0)
    keep = np.linalg.norm(p[:, :2] - center, axis=1) > 0.3
    return _cloud(p[keep], np.tile([0, 0, 1], (int(keep.sum()), 1)))


def nan_coordinate():
    cloud = sphere_with_hole()
    cloud["positions"][17, 1] = np.nan
    return cloud


def inf_coordinate():
    cloud = sphere_with_hole()
    cloud["positions"][42, 2] = np.inf
    return cloud


def duplicate_points():
    """Every 5th point twice (a scanner's overlapping passes): kept, both copies."""
    base = sphere_with_hole()
    p, n = base["positions"], base["normals"]
    order = np.sort(np.concatenate([np.arange(len(p)), np.arange(0, len(p), 5)]))
    return _cloud(p[order], n[order])


def all_duplicates():
    """Every point at the same place."""
    return _cloud(np.tile(np.float32([1.0, 2.0, 3.0]), (50, 1)))


def zero_normals():
    base = sphere_with_hole()
    return _cloud(base["positions"], np.zeros_like(base["positions"]))


def some_zero_normals():
    base = sphere_with_hole()
    normals = base["normals"].copy()
    normals[::7] = 0.0
    return _cloud(base["positions"], normals)


def missing_normals():
    return _cloud(sphere_with_hole()["positions"])


def offset_1e6():
    """The holed sphere scaled to radius 100 (spacing ~3.6) and moved to x = y = z = 1e6: float32
    keeps ~0.06 there, fine for that spacing."""
    base = sphere_with_hole()
    return _cloud(base["positions"] * 100.0 + np.float32(1e6), base["normals"])


def non_uniform_density():
    """A sheet whose left half is 10x denser than its right half, with a hole in the sparse half."""
    rng = np.random.default_rng(7)
    dense = np.column_stack([rng.uniform(0, 1, 8000), rng.uniform(0, 1, 8000), np.zeros(8000)])
    sparse = np.column_stack([rng.uniform(1, 2, 800), rng.uniform(0, 1, 800), np.zeros(800)])
    p = np.concatenate([dense, sparse]).astype(np.float32)
    keep = np.linalg.norm(p[:, :2] - [1.5, 0.5], axis=1) > 0.2
    p = p[keep]
    return _cloud(p, np.tile([0, 0, 1], (len(p), 1)))


def no_hole():
    p, n = _sphere()
    return _cloud(p, n)


def hole_larger_than_half():
    """A sphere with everything above z = -0.3 cut away: the missing part is 65 % of it."""
    p, n = _sphere()
    keep = p[:, 2] < -0.3
    return _cloud(p[keep], n[keep])


def two_touching_holes():
    """Two caps cut from a sphere whose rims touch (the caps overlap a little)."""
    p, n = _sphere()
    a = np.float32([np.sin(0.45), 0, np.cos(0.45)])
    b = np.float32([-np.sin(0.45), 0, np.cos(0.45)])
    keep = (p @ a < np.cos(0.5)) & (p @ b < np.cos(0.5))
    return _cloud(p[keep], n[keep])


def mesh_with_faces():
    """A triangulated sphere-with-hole mesh: the vertices are the points, the faces are kept."""
    base = sphere_with_hole()
    count = len(base["positions"])
    faces = [(i, i + 1, i + 2) for i in range(0, count - 2, 3)]
    return _cloud(base["positions"], base["normals"], faces=faces)


def _scaled(factor):
    """The holed sphere scaled by `factor` (its spacing 0.062 * factor), same normals."""
    base = sphere_with_hole()
    return _cloud((base["positions"].astype(np.float64) * factor).astype(np.float32), base["normals"])


def scale_1e_minus_4():
    """The holed sphere in units of 1e-4 (a scan in metres at 6 micrometre spacing): the fill must
    match the unit sphere's, point for point up to scale."""
    return _scaled(1e-4)


def spacing_1e_minus_9():
    return _scaled(1e-9 / 0.062)


def spacing_1e9():
    return _scaled(1e9 / 0.062)


def coordinates_1e30():
    """Radius 1e30: squared distances overflow float32."""
    return _scaled(1e30)


def random_sign_normals():
    """Scanner normals with a random sign per point: unusable as oriented normals."""
    base = sphere_with_hole()
    signs = np.where(np.random.default_rng(3).random(len(base["normals"])) < 0.5, -1.0, 1.0).astype(np.float32)
    return _cloud(base["positions"], base["normals"] * signs[:, None])


def alternating_normals():
    """Every other normal flipped."""
    base = sphere_with_hole()
    signs = np.where(np.arange(len(base["normals"])) % 2 == 0, 1.0, -1.0).astype(np.float32)
    return _cloud(base["positions"], base["normals"] * signs[:, None])


CLOUD_CASES = {f.__name__: f for f in (
    empty, one_point, ten_points, collinear, coplanar, coplanar_with_hole, nan_coordinate, inf_coordinate,
    duplicate_points, all_duplicates, zero_normals, some_zero_normals, missing_normals, offset_1e6,
    non_uniform_density, no_hole, hole_larger_than_half, two_touching_holes, mesh_with_faces, scale_1e_minus_4,
    spacing_1e_minus_9, spacing_1e9, coordinates_1e30, random_sign_normals, alternating_normals)}

#: sphere cases -> (centre, radius) of the sphere their hole was cut from (new points belong on it)
SPHERES = {"offset_1e6": (1e6, 100.0), "scale_1e_minus_4": (0.0, 1e-4), "spacing_1e_minus_9": (0.0, 1e-9 / 0.062),
           "spacing_1e9": (0.0, 1e9 / 0.062), "coordinates_1e30": (0.0, 1e30), "random_sign_normals": (0.0, 1.0),
           "alternating_normals": (0.0, 1.0)}


# --------------------------------------------------------------------------- file cases


def _binary_ply(count_declared=20, count_written=20, extra_header=""):
    header = ("ply\nformat binary_little_endian 1.0\n"
              f"element vertex {count_declared}\nproperty float x\nproperty float y\nproperty float z\n"
              f"{extra_header}end_header\n").encode()
    body = b"".join(struct.pack("<3f", i, 2 * i, 3 * i) for i in range(count_written))
    return header + body


FILE_CASES = {
    "header_truncated": lambda: b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nprop",
    "header_no_magic": lambda: b"PLY?\nformat ascii 1.0\nend_header\n",
    "header_garbled": lambda: bytes(range(256)) * 4,
    "header_bad_format": lambda: b"ply\nformat binary_middle_endian 1.0\nelement vertex 1\nproperty float x\n"
                                 b"property float y\nproperty float z\nend_header\n\0\0\0\0\0\0\0\0\0\0\0\0",
    "header_unknown_type": lambda: b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\n"
                                   b"property float y\nproperty float z\nend_header\n1 2 3\n",
    "header_no_xyz": lambda: b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float a\nend_header\n1\n",
    "header_lies_count": lambda: _binary_ply(count_declared=1000, count_written=20),
    "header_lies_huge": lambda: _binary_ply(count_declared=4_000_000_000_000, count_written=20),
    "header_negative_count": lambda: b"ply\nformat ascii 1.0\nelement vertex -5\nproperty float x\n"
                                     b"property float y\nproperty float z\nend_header\n",
    "ascii_truncated_row": lambda: b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                   b"property float z\nend_header\n0 0 0\n1 1 1\n2 2\n",
    "ascii_bad_token": lambda: b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
                               b"property float z\nend_header\n0 0 0\n1 one 1\n",
    "face_lies_list": lambda: _binary_ply(extra_header="element face 1\nproperty list uchar int vertex_indices\n")
                               + struct.pack("<B", 200) + b"\0" * 8,
    "empty_file": lambda: b"",
}


# --------------------------------------------------------------------------- the contract

#: case -> (detect outcome, fill outcome). An outcome is ("ok", None) or ("error", message
#: fragment, case-insensitive regex). "ok" fills also promise: input rows first, bit-identical.
ERROR_TOO_FEW = ("error", r"at least 17 points")
ERROR_NONFINITE = ("error", r"non-finite coordinate")
OK = ("ok", None)

EXPECTED = {
    "empty": (("error", r"no points"), ("error", r"no points|got 0")),  # CLI fill: pipeline message
    "one_point": (ERROR_TOO_FEW, ERROR_TOO_FEW),
    "ten_points": (ERROR_TOO_FEW, ERROR_TOO_FEW),
    "collinear": (OK, OK),
    "coplanar": (OK, OK),
    "coplanar_with_hole": (OK, OK),
    "nan_coordinate": (ERROR_NONFINITE, ERROR_NONFINITE),
    "inf_coordinate": (ERROR_NONFINITE, ERROR_NONFINITE),
    "duplicate_points": (OK, OK),
    "all_duplicates": (OK, OK),
    "zero_normals": (OK, OK),
    "some_zero_normals": (OK, OK),
    "missing_normals": (OK, OK),
    "offset_1e6": (OK, OK),
    "non_uniform_density": (OK, OK),
    "no_hole": (OK, OK),
    "hole_larger_than_half": (OK, OK),
    "two_touching_holes": (OK, OK),
    "mesh_with_faces": (OK, OK),
    "scale_1e_minus_4": (OK, OK),
    "spacing_1e_minus_9": (OK, OK),
    "spacing_1e9": (OK, OK),
    "coordinates_1e30": (OK, OK),
    "random_sign_normals": (OK, OK),
    "alternating_normals": (OK, OK),
}

#: the row named in the non-finite error
BAD_ROW = {"nan_coordinate": 17, "inf_coordinate": 42}

#: file case -> message fragment (regex) every front end reports; all are input errors (exit 3)
FILE_ERRORS = {
    "header_truncated": r"header",
    "header_no_magic": r"not a PLY file|magic|ply",
    "header_garbled": r"not a PLY file|magic|ply",
    "header_bad_format": r"format",
    "header_unknown_type": r"type|float128",
    "header_no_xyz": r"x, y|\bx\b",
    "header_lies_count": r"vertex|row|end of file|truncated|bytes",
    "header_lies_huge": r"vertex|row|end of file|truncated|bytes|count",
    "header_negative_count": r"count|-5",
    "ascii_truncated_row": r"row 2|line|end of file",
    "ascii_bad_token": r"row 1|line|one",
    "face_lies_list": r"face|row|end of file|bytes",
    "empty_file": r"empty|not a PLY file|header|ply",
}


def write_cloud_ply(path, case: dict, ascii=False):
    """Write a cloud case as a binary little-endian PLY (faces as an int list element)."""
    p, n, attrs, faces = case["positions"], case["normals"], case["attributes"], case.get("faces")
    props = ["property float x", "property float y", "property float z"]
    columns = [p]
    if n is not None:
        props += ["property float nx", "property float ny", "property float nz"]
        columns.append(n)
    header = ["ply", "format binary_little_endian 1.0", f"element vertex {len(p)}", *props,
              "property uchar intensity"]
    if faces:
        header += [f"element face {len(faces)}", "property list uchar int vertex_indices"]
    header.append("end_header")
    record = np.dtype([("xyz", "<f4", (3,))] + ([("n", "<f4", (3,))] if n is not None else []) + [("i", "u1")])
    rows = np.zeros(len(p), record)
    rows["xyz"] = p
    if n is not None:
        rows["n"] = n
    rows["i"] = attrs["intensity"]
    data = ("\n".join(header) + "\n").encode() + rows.tobytes()
    if faces:
        data += b"".join(struct.pack("<B3i", 3, *face) for face in faces)
    with open(path, "wb") as file:
        file.write(data)
