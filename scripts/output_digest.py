#!/usr/bin/env python3
"""Fixed inputs through build/bin/mend, one SHA-256 per output: the check that a refactoring
leaves the results bit for bit as they were.

    /usr/bin/python3 scripts/output_digest.py run OUT_DIR            # writes inputs and outputs, prints digests
    /usr/bin/python3 scripts/output_digest.py compare REF_DIR NEW_DIR  # per output: same, or what moved

The inputs are written by this script alone (no Mend code involved), so they are the same
bytes on every checkout: the glmark2 bunny and five meshes of the shared corpus as vertex
clouds with area-weighted vertex normals, scaled into the unit box, with holes cut at fixed
places (every vertex within a radius of a few fixed vertices removed); a rippled plane (a
jittered grid with a colour and a float column, and a copy with every seventh point doubled);
a bumpy sphere; and the fertility model without normals (so normals are estimated). Each runs
through `mend fill` (defaults, `--detail off`, `--operator laplacian`) and `mend detect`;
the plane also with `--detail-everywhere`, and through the Python API (`mend.fill_holes`,
whose attribute transfer runs in Python).
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
MEND = REPO / "build" / "bin" / "mend"
CORPUS = Path("/work/shared/corpus")
BUNNY = Path("/usr/share/glmark2/models/bunny.obj")

# name -> (OBJ file, hole radii in the unit box, seed vertices as fractions of the vertex count)
MESHES = {
    "bunny": (BUNNY, (0.1, 0.05, 0.05), (0.13, 0.47, 0.81)),
    "bumpy_cube": (CORPUS / "bumpy-cube.obj", (0.08, 0.05), (0.21, 0.66)),
    "camelhead": (CORPUS / "camelhead.obj", (0.07,), (0.37,)),
    "lion": (CORPUS / "lion.obj", (0.06, 0.04), (0.18, 0.72)),
    "armadillo": (CORPUS / "armadillo.obj", (0.05,), (0.55,)),
}

MODES = {
    "fill": ["fill"],
    "smooth": ["fill", "--detail", "off"],
    "laplacian": ["fill", "--operator", "laplacian"],
    "detect": ["detect"],
}


def read_obj(path: Path):
    vertices, faces = [], []
    for line in path.read_text().splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "v":
            vertices.append([float(x) for x in parts[1:4]])
        elif parts[0] == "f":
            ids = [int(p.split("/")[0]) - 1 for p in parts[1:]]
            faces.extend([ids[0], ids[i], ids[i + 1]] for i in range(1, len(ids) - 1))
    return np.array(vertices, dtype=np.float64), np.array(faces, dtype=np.int64)


def vertex_normals(vertices, faces):
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    face = np.cross(b - a, c - a)  # area-weighted
    normals = np.zeros_like(vertices)
    for i in range(3):
        np.add.at(normals, faces[:, i], face)
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    return normals / np.where(length > 0, length, 1.0)


def unit_box(vertices):
    low, high = vertices.min(axis=0), vertices.max(axis=0)
    return (vertices - low) / (high - low).max()


def cut(positions, radii, seeds):
    keep = np.ones(len(positions), dtype=bool)
    for radius, fraction in zip(radii, seeds):
        center = positions[int(fraction * (len(positions) - 1))]
        keep &= np.linalg.norm(positions - center, axis=1) > radius
    return keep


def write_ply(path: Path, positions, normals=None, columns=()):
    """Binary little-endian PLY: x y z [nx ny nz] then (name, dtype, values) columns."""
    names = [("x", "f4"), ("y", "f4"), ("z", "f4")]
    arrays = [positions[:, 0], positions[:, 1], positions[:, 2]]
    if normals is not None:
        names += [("nx", "f4"), ("ny", "f4"), ("nz", "f4")]
        arrays += [normals[:, 0], normals[:, 1], normals[:, 2]]
    for name, dtype, values in columns:
        names.append((name, dtype))
        arrays.append(values)
    record = np.empty(len(positions), dtype=[(n, "<" + t) for n, t in names])
    for (name, _), values in zip(names, arrays):
        record[name] = values
    ply_type = {"f4": "float", "u1": "uchar", "i4": "int"}
    header = ["ply", "format binary_little_endian 1.0", f"element vertex {len(positions)}"]
    header += [f"property {ply_type[t]} {n}" for n, t in names] + ["end_header"]
    path.write_bytes(("\n".join(header) + "\n").encode() + record.tobytes())


def rippled_plane(rng):
    side = 140
    grid = np.stack(np.meshgrid(np.arange(side), np.arange(side)), axis=-1).reshape(-1, 2).astype(np.float64)
    grid = (grid + rng.uniform(-0.25, 0.25, grid.shape)) / side
    height = 0.003 * np.sin(200 * grid[:, 0]) * np.cos(170 * grid[:, 1])
    positions = np.column_stack([grid, height])
    dz_dx = 0.6 * np.cos(200 * grid[:, 0]) * np.cos(170 * grid[:, 1])
    dz_dy = -0.51 * np.sin(200 * grid[:, 0]) * np.sin(170 * grid[:, 1])
    normals = np.column_stack([-dz_dx, -dz_dy, np.ones(len(grid))])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    keep = cut(positions, (0.09, 0.06), (0.31, 0.64))
    red = (255 * grid[:, 0]).astype(np.uint8)
    quality = (grid[:, 1] * 3.0).astype(np.float32)
    return positions[keep], normals[keep], [("red", "u1", red[keep]), ("quality", "f4", quality[keep])]


def bumpy_sphere(rng):
    count = 20000
    index = np.arange(count) + 0.5
    phi = np.arccos(1 - 2 * index / count)
    theta = np.pi * (1 + 5**0.5) * index
    directions = np.column_stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)])
    centers = rng.normal(size=(60, 3))
    centers /= np.linalg.norm(centers, axis=1, keepdims=True)
    bumps = np.exp(-((directions @ centers.T - 1.0) ** 2) / 2e-3).sum(axis=1) * 0.03
    positions = directions * (0.5 + bumps[:, None])
    keep = cut(positions, (0.15, 0.1), (0.25, 0.7))
    return positions[keep], directions[keep]


def write_inputs(directory: Path) -> list:
    directory.mkdir(parents=True, exist_ok=True)
    inputs = []
    for name, (path, radii, seeds) in MESHES.items():
        vertices, faces = read_obj(path)
        positions = unit_box(vertices)
        normals = vertex_normals(vertices, faces)
        keep = cut(positions, radii, seeds)
        write_ply(directory / f"{name}.ply", positions[keep], normals[keep])
        inputs.append(name)
    vertices, faces = read_obj(CORPUS / "fertility.obj")
    positions = unit_box(vertices)
    write_ply(directory / "fertility_no_normals.ply", positions[cut(positions, (0.12, 0.1), (0.4, 0.8))])
    inputs.append("fertility_no_normals")
    rng = np.random.default_rng(7)
    plane, plane_normals, columns = rippled_plane(rng)
    write_ply(directory / "plane.ply", plane, plane_normals, columns)
    inputs.append("plane")
    doubled = np.concatenate([np.arange(len(plane)), np.arange(0, len(plane), 7)])
    doubled.sort(kind="stable")
    write_ply(directory / "plane_coincident.ply", plane[doubled], plane_normals[doubled],
              [(n, t, v[doubled]) for n, t, v in columns])
    inputs.append("plane_coincident")
    sphere, sphere_normals = bumpy_sphere(rng)
    write_ply(directory / "sphere.ply", sphere, sphere_normals)
    inputs.append("sphere")
    return inputs


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def python_api_output(source: Path, target: Path) -> None:
    sys.path.insert(0, str(REPO / "addon"))
    import mend  # noqa: PLC0415

    cloud = mend.read_ply(source)
    result = mend.fill_holes(cloud, seed=0)
    mend.write_ply(target, result.to_point_cloud())


def run(directory: Path) -> dict:
    inputs = write_inputs(directory / "inputs")
    outputs = directory / "outputs"
    outputs.mkdir(parents=True, exist_ok=True)
    digests = {f"input/{name}": digest(directory / "inputs" / f"{name}.ply") for name in inputs}
    jobs = [(name, mode, MODES[mode]) for name in inputs for mode in MODES]
    usage = subprocess.run([str(MEND), "fill", "--help"], capture_output=True, text=True).stdout
    everywhere = "--detail-on-every-point" if "--detail-on-every-point" in usage else "--detail-everywhere"
    jobs.append(("plane", "everywhere", ["fill", everywhere]))
    for name, mode, arguments in jobs:
        target = outputs / f"{name}.{mode}.ply"
        target.unlink(missing_ok=True)
        command = [str(MEND), arguments[0], str(directory / "inputs" / f"{name}.ply"), "-o", str(target), "-q",
                   *arguments[1:]]
        done = subprocess.run(command, capture_output=True, text=True)
        if done.returncode != 0:
            digests[f"{name}/{mode}"] = f"exit {done.returncode}: {done.stderr.strip()}"
            continue
        digests[f"{name}/{mode}"] = digest(target)
    target = outputs / "plane.python.ply"
    target.unlink(missing_ok=True)
    python_api_output(directory / "inputs" / "plane.ply", target)
    digests["plane/python"] = digest(target)
    (directory / "digests.json").write_text(json.dumps(digests, indent=1, sort_keys=True) + "\n")
    for key in sorted(digests):
        print(f"{digests[key][:16]}  {key}")
    return digests


def describe_difference(reference: Path, new: Path) -> str:
    """How two outputs of the same input differ: row counts, moved rows and by how much."""
    sys.path.insert(0, str(REPO / "addon"))
    import mend  # noqa: PLC0415

    a, b = mend.read_ply(reference), mend.read_ply(new)
    if len(a.positions) != len(b.positions):
        return f"{len(a.positions)} -> {len(b.positions)} rows"
    moved = np.linalg.norm(a.positions.astype(np.float64) - b.positions, axis=1)
    parts = [f"{int((moved > 0).sum())} of {len(moved)} rows moved, max {moved.max():.3g}"]
    for name in sorted(set(a.attributes) | set(b.attributes)):
        left, right = a.attributes.get(name), b.attributes.get(name)
        if left is None or right is None or left.shape != right.shape:
            parts.append(f"column {name} added or removed")
        elif not np.array_equal(left, right):
            parts.append(f"{name}: {int((left != right).reshape(len(left), -1).any(axis=1).sum())} rows differ")
    if a.normals is not None and b.normals is not None and not np.array_equal(a.normals, b.normals):
        parts.append(f"normals: {int((a.normals != b.normals).any(axis=1).sum())} rows differ")
    return "; ".join(parts)


def compare(reference: Path, new: Path) -> int:
    old = json.loads((reference / "digests.json").read_text())
    now = json.loads((new / "digests.json").read_text())
    changed = 0
    for key in sorted(set(old) | set(now)):
        if old.get(key) == now.get(key):
            print(f"same       {key}")
            continue
        changed += 1
        if key.startswith("input/") or "/" not in key or key not in old or key not in now:
            print(f"DIFFERENT  {key}")
            continue
        name, mode = key.split("/")
        print(f"DIFFERENT  {key}: "
              f"{describe_difference(reference / 'outputs' / f'{name}.{mode}.ply', new / 'outputs' / f'{name}.{mode}.ply')}")
    print(f"{changed} of {len(set(old) | set(now))} differ")
    return 1 if changed else 0


def main(argv: list) -> int:
    if len(argv) == 2 and argv[0] == "run":
        run(Path(argv[1]))
        return 0
    if len(argv) == 3 and argv[0] == "compare":
        return compare(Path(argv[1]), Path(argv[2]))
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
