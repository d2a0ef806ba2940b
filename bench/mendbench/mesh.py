"""Triangle meshes for the benchmark: a small OBJ reader, procedural surfaces with known
detail, unit-box scaling and area-weighted vertex normals. Self-contained (numpy only)."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

BUNNY_OBJ = "/usr/share/glmark2/models/bunny.obj"


@dataclass
class Mesh:
    """vertices (V,3) float64, faces (F,3) int64, normals (V,3) unit float64."""

    name: str
    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray = None
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        self.vertices = np.ascontiguousarray(self.vertices, dtype=np.float64)
        self.faces = np.ascontiguousarray(self.faces, dtype=np.int64)
        if self.normals is None:
            self.normals = vertex_normals(self.vertices, self.faces)


def read_obj(path: str) -> tuple[np.ndarray, np.ndarray]:
    """Reads the ``v`` and ``f`` lines of an OBJ file (polygons fanned into triangles,
    ``v/vt/vn`` references and negative indices accepted). Returns (vertices, faces)."""
    verts, faces = [], []
    with open(path, "r", encoding="utf-8", errors="replace") as fh:
        for line in fh:
            if line.startswith("v "):
                verts.append([float(t) for t in line.split()[1:4]])
            elif line.startswith("f "):
                idx = []
                for tok in line.split()[1:]:
                    i = int(tok.split("/")[0])
                    idx.append(i - 1 if i > 0 else len(verts) + i)
                for k in range(1, len(idx) - 1):
                    faces.append([idx[0], idx[k], idx[k + 1]])
    return np.asarray(verts, dtype=np.float64), np.asarray(faces, dtype=np.int64).reshape(-1, 3)


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals (sum of the unnormalised face cross products)."""
    v = vertices
    fn = np.cross(v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]])
    n = np.zeros_like(v)
    for k in range(3):
        np.add.at(n, faces[:, k], fn)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return n / np.where(length > 0, length, 1.0)


def remove_unreferenced(vertices: np.ndarray, faces: np.ndarray):
    used = np.zeros(len(vertices), dtype=bool)
    used[faces.ravel()] = True
    remap = np.cumsum(used) - 1
    return vertices[used], remap[faces]


def to_unit_box(vertices: np.ndarray) -> np.ndarray:
    """Translates the bounding box's min corner to the origin and scales its largest side to 1
    (the paper's "unit bounding box"). The result is rounded to float32 and returned as float64,
    so the true mesh and the float32 input cloud share exactly the same vertex values."""
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    v = (vertices - lo) / float((hi - lo).max())
    return v.astype(np.float32).astype(np.float64)


def boundary_vertices(faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """Mask of vertices on a border edge (an edge used by exactly one triangle)."""
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    key = e[:, 0] * n_vertices + e[:, 1]
    uniq, counts = np.unique(key, return_counts=True)
    border = uniq[counts == 1]
    mask = np.zeros(n_vertices, dtype=bool)
    mask[border // n_vertices] = True
    mask[border % n_vertices] = True
    return mask


def _finish(name, v, f, meta):
    v, f = remove_unreferenced(v, f)
    return Mesh(name, to_unit_box(v), f, meta=meta)


def bunny(path: str = BUNNY_OBJ) -> Mesh:
    v, f = read_obj(path)
    return _finish("bunny", v, f, {"source": path})


def _bumps(rng, n, amplitude, sigma):
    """n Gaussian bumps of height +-amplitude (random sign) and width sigma."""
    signs = rng.choice([-1.0, 1.0], size=n)
    return signs * amplitude, sigma


def plane_ripples(n: int = 181, wavelength: float = 0.05, ripple: float = 0.004,
                  n_bumps: int = 40, bump: float = 0.008, bump_sigma: float = 0.012,
                  seed: int = 7) -> Mesh:
    """A unit square height field z = ripple*sin(2 pi x/w)*sin(2 pi y/w) + sum of Gaussian bumps
    of amplitude +-bump (sigma bump_sigma) at random places; n x n vertex grid."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, n)
    x, y = np.meshgrid(t, t, indexing="ij")
    z = ripple * np.sin(2 * np.pi * x / wavelength) * np.sin(2 * np.pi * y / wavelength)
    centres = rng.uniform(0.05, 0.95, size=(n_bumps, 2))
    amps, s = _bumps(rng, n_bumps, bump, bump_sigma)
    for (cx, cy), a in zip(centres, amps):
        z += a * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2 * s * s))
    v = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)
    f = grid_faces(n, n)
    meta = {"wavelength": wavelength, "ripple_amplitude": ripple, "bumps": n_bumps,
            "bump_amplitude": bump, "bump_sigma": bump_sigma, "grid": n, "seed": seed}
    return _finish("plane", v, f, meta)


def grid_faces(nx: int, ny: int) -> np.ndarray:
    """Two triangles per cell of an nx x ny vertex grid (index i*ny + j), alternating diagonals."""
    i, j = np.meshgrid(np.arange(nx - 1), np.arange(ny - 1), indexing="ij")
    i, j = i.ravel(), j.ravel()
    a, b, c, d = i * ny + j, (i + 1) * ny + j, (i + 1) * ny + j + 1, i * ny + j + 1
    flip = (i + j) % 2 == 1
    t1 = np.where(flip[:, None], np.stack([a, b, d], 1), np.stack([a, b, c], 1))
    t2 = np.where(flip[:, None], np.stack([b, c, d], 1), np.stack([a, c, d], 1))
    return np.concatenate([t1, t2])


def icosphere(level: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit icosphere, each level splitting every triangle in four."""
    p = (1 + 5 ** 0.5) / 2
    v = np.array([[-1, p, 0], [1, p, 0], [-1, -p, 0], [1, -p, 0], [0, -1, p], [0, 1, p],
                  [0, -1, -p], [0, 1, -p], [p, 0, -1], [p, 0, 1], [-p, 0, -1], [-p, 0, 1]], float)
    f = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9],
                  [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2],
                  [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10],
                  [8, 6, 7], [9, 8, 1]])
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    for _ in range(level):
        e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
        uniq, inv = np.unique(e, axis=0, return_inverse=True)
        inv = inv.ravel()
        mid = v[uniq[:, 0]] + v[uniq[:, 1]]
        mid /= np.linalg.norm(mid, axis=1, keepdims=True)
        m = inv.reshape(3, -1).T + len(v)  # midpoints of edges (01, 12, 20)
        v = np.concatenate([v, mid])
        a, b, c = f[:, 0], f[:, 1], f[:, 2]
        m01, m12, m20 = m[:, 0], m[:, 1], m[:, 2]
        f = np.concatenate([np.stack([a, m01, m20], 1), np.stack([b, m12, m01], 1),
                            np.stack([c, m20, m12], 1), np.stack([m01, m12, m20], 1)])
    return v, f


def sphere_bumps(level: int = 6, n_bumps: int = 120, bump: float = 0.012,
                 bump_sigma: float = 0.02, ripple: float = 0.003, frequency: int = 48,
                 seed: int = 11) -> Mesh:
    """Sphere of diameter 1 whose radius carries random Gaussian bumps (amplitude +-bump,
    geodesic sigma bump_sigma, in units of the box) and a ripple
    ripple*sin(f*theta)*sin(f*phi)."""
    rng = np.random.default_rng(seed)
    u, f = icosphere(level)
    radius = np.full(len(u), 0.5)
    centres = rng.normal(size=(n_bumps, 3))
    centres /= np.linalg.norm(centres, axis=1, keepdims=True)
    amps, s = _bumps(rng, n_bumps, bump, bump_sigma)
    for c, a in zip(centres, amps):
        ang = np.arccos(np.clip(u @ c, -1, 1)) * 0.5  # geodesic distance on the r=0.5 sphere
        radius += a * np.exp(-ang ** 2 / (2 * s * s))
    theta = np.arccos(np.clip(u[:, 2], -1, 1))
    phi = np.arctan2(u[:, 1], u[:, 0])
    radius += ripple * np.sin(frequency * theta) * np.sin(frequency * phi)
    v = u * radius[:, None]
    meta = {"level": level, "bumps": n_bumps, "bump_amplitude": bump, "bump_sigma": bump_sigma,
            "ripple_amplitude": ripple, "ripple_frequency": frequency, "seed": seed}
    return _finish("sphere", v, f, meta)


def torus(major: float = 0.35, minor: float = 0.15, n_major: int = 360, n_minor: int = 160,
          ripple: float = 0.002, frequency: int = 40) -> Mesh:
    """Torus (radii major, minor before unit-box scaling) on an n_major x n_minor vertex grid, the
    tube's radius carrying a ripple ripple*sin(f*u)*sin(f*v/2): convex outside, saddle-shaped
    inside, so holes there test a smooth patch on both kinds of curvature."""
    u = np.linspace(0.0, 2 * np.pi, n_major, endpoint=False)
    v = np.linspace(0.0, 2 * np.pi, n_minor, endpoint=False)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    tube = minor + ripple * np.sin(frequency * uu) * np.sin(frequency // 2 * vv)
    ring = major + tube * np.cos(vv)
    v3 = np.stack([ring * np.cos(uu), ring * np.sin(uu), tube * np.sin(vv)], axis=-1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n_major), np.arange(n_minor), indexing="ij")
    i, j = i.ravel(), j.ravel()
    a = i * n_minor + j
    b = ((i + 1) % n_major) * n_minor + j
    c = ((i + 1) % n_major) * n_minor + (j + 1) % n_minor
    d = i * n_minor + (j + 1) % n_minor
    f = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    meta = {"major": major, "minor": minor, "grid": [n_major, n_minor], "ripple_amplitude": ripple,
            "ripple_frequency": frequency}
    return _finish("torus", v3, f, meta)


GLMARK2_MODELS = "/usr/share/glmark2/models"


def read_3ds(path: str) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and triangles of every mesh object of a 3D Studio file (chunks: 0x4D4D main,
    0x3D3D editor, 0x4000 object with a name, 0x4100 mesh, 0x4110 vertex list, 0x4120 faces)."""
    import struct  # noqa: PLC0415

    data = Path(path).read_bytes()
    vertices, faces, offset = [], [], 0

    def walk(start, end):
        nonlocal offset
        while start + 6 <= end:
            chunk, length = struct.unpack_from("<HI", data, start)
            if length < 6 or start + length > end:
                break
            body = start + 6
            if chunk in (0x4D4D, 0x3D3D, 0x4100):
                walk(body, start + length)
            elif chunk == 0x4000:
                name_end = data.index(b"\0", body)
                walk(name_end + 1, start + length)
            elif chunk == 0x4110:
                (count,) = struct.unpack_from("<H", data, body)
                vertices.append(np.frombuffer(data, "<f4", 3 * count, body + 2).reshape(count, 3))
            elif chunk == 0x4120 and vertices:
                (count,) = struct.unpack_from("<H", data, body)
                tri = np.frombuffer(data, "<u2", 4 * count, body + 2).reshape(count, 4)[:, :3]
                faces.append(tri.astype(np.int64) + offset)
                offset += len(vertices[-1])
            start += length

    walk(0, len(data))
    if not faces:
        raise ValueError(f"{path}: no triangle mesh")
    # vertex lists without faces (none in glmark2's files) would shift the offsets: keep pairs
    return np.concatenate(vertices[: len(faces)]).astype(np.float64), np.concatenate(faces)


def weld(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merges vertices at the same place (3DS splits them along texture seams, which would
    leave two half normals and a seam of coincident points) and drops the triangles that
    collapse."""
    unique, inverse = np.unique(vertices, axis=0, return_inverse=True)
    f = inverse.reshape(-1)[faces]
    keep = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])
    return unique, f[keep]


def glmark2_model(name: str) -> Mesh:
    """One of the other meshes glmark2-data ships (decimated scans and a procedural rock):
    models Mend's parameters were never measured on, for a check on unseen data."""
    path = f"{GLMARK2_MODELS}/{name}.3ds"
    v, f = weld(*read_3ds(path))
    return _finish(name, v, f, {"source": path})


def clean(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Drops degenerate triangles (a repeated corner), duplicate triangles and unreferenced
    vertices."""
    f = faces[(faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])]
    _, first = np.unique(np.sort(f, axis=1), axis=0, return_index=True)
    return remove_unreferenced(vertices, f[np.sort(first)])


def corpus_model(name: str, folder: Path | None = None) -> Mesh:
    """One of the real meshes of ``../shared/corpus`` (its README says what each is)."""
    path = (folder or CORPUS) / f"{name}.obj"
    if not path.exists():
        raise FileNotFoundError(f"{path} not found: the corpus lies in ../shared/corpus beside the "
                                f"repository (or set MENDBENCH_CORPUS)")
    v, f = clean(*read_obj(str(path)))
    return Mesh(name, to_unit_box(v), f, meta={"source": str(path)})


def geodesic_patch(m: Mesh, radius: float, direction, name: str) -> Mesh:
    """An open sheet cut from a closed model: the triangles whose corners all lie within edge-path
    distance ``radius`` of the vertex farthest along ``direction``, the connected piece holding
    that vertex, scaled into the unit box again. Its outer loop is a true border."""
    from scipy.sparse.csgraph import connected_components, dijkstra  # noqa: PLC0415

    from .holes import edge_graph  # noqa: PLC0415

    graph = edge_graph(m.vertices, m.faces)
    centre = int(np.argmax(m.vertices @ np.asarray(direction, float)))
    d = dijkstra(graph, directed=False, indices=centre, limit=radius)
    f = m.faces[(d[m.faces] < radius).all(axis=1)]
    v, f = remove_unreferenced(m.vertices, f)
    n = len(v)
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    from scipy.sparse import coo_matrix  # noqa: PLC0415

    _, label = connected_components(coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n)),
                                    directed=False)
    keep_label = label[np.argmin(np.linalg.norm(v - m.vertices[centre], axis=1))]
    f = f[label[f[:, 0]] == keep_label]
    v, f = remove_unreferenced(v, f)
    return Mesh(name, to_unit_box(v), f, meta={"cut_from": m.name, "radius": radius,
                                               "direction": list(map(float, direction))})


def sheet(n: int = 170, seed: int = 5) -> Mesh:
    """A single range view, procedural: a jittered grid over a curved, bumpy, rippled dome whose
    outline is a wavy closed curve, triangulated in the plane. The outline is the sheet's true
    border; about 18k vertices."""
    from scipy.spatial import Delaunay  # noqa: PLC0415

    rng = np.random.default_rng(seed)
    t = np.linspace(-0.5, 0.5, n)
    x, y = np.meshgrid(t, t, indexing="ij")
    step = t[1] - t[0]
    xy = np.stack([x.ravel(), y.ravel()], 1) + rng.uniform(-0.3, 0.3, size=(n * n, 2)) * step

    def outline(theta):
        return 0.46 * (1 + 0.10 * np.sin(3 * theta + 0.4) + 0.05 * np.sin(5 * theta + 1.3))

    inside = np.hypot(xy[:, 0], xy[:, 1]) < outline(np.arctan2(xy[:, 1], xy[:, 0]))
    xy = xy[inside]
    tri = Delaunay(xy).simplices
    cen = xy[tri].mean(axis=1)
    tri = tri[np.hypot(cen[:, 0], cen[:, 1]) < outline(np.arctan2(cen[:, 1], cen[:, 0]))]
    edge = np.linalg.norm(xy[tri] - xy[np.roll(tri, 1, axis=1)], axis=2).max(axis=1)
    tri = tri[edge < 2.5 * step]
    px, py = xy[:, 0], xy[:, 1]
    z = 0.35 * (px * px + 0.6 * py * py)
    z += 0.003 * np.sin(2 * np.pi * px / 0.045) * np.sin(2 * np.pi * py / 0.06)
    for cx, cy, a in zip(*rng.uniform(-0.45, 0.45, size=(2, 30)), rng.choice([-1.0, 1.0], 30) * 0.006):
        z += a * np.exp(-((px - cx) ** 2 + (py - cy) ** 2) / (2 * 0.015 ** 2))
    v = np.stack([px, py, z], 1)
    return _finish("sheet", v, tri, {"grid": n, "seed": seed})


CORPUS = Path(os.environ.get("MENDBENCH_CORPUS", Path(__file__).resolve().parents[3] / "shared" / "corpus"))


@dataclass(frozen=True)
class Model:
    """A benchmark model: how to make it, which group it is in and what kind of surface it is.

    group: ``procedural`` (surfaces with known relief), ``tuning`` (real models defaults and
    rules are chosen on) or ``check`` (real models that are only reported). relief: the surface
    carries detail shorter than the benchmark's 5-spacing window (scanned or carved relief,
    procedural bumps and ripples), as opposed to smooth, CAD or coarse surfaces whose vertices
    sample a shape and nothing finer. sheet: an open sheet, whose outer loop is a true border."""

    name: str
    make: object
    group: str
    kind: str
    relief: bool
    sheet: bool = False


def _corpus(name):
    return lambda: corpus_model(name)


MODEL_LIST = [
    Model("plane", plane_ripples, "procedural", "rippled plane with bumps (open sheet)", True, sheet=True),
    Model("sphere", sphere_bumps, "procedural", "bumpy, rippled sphere", True),
    Model("torus", torus, "procedural", "rippled torus", True),
    Model("sheet", sheet, "procedural", "range view of a bumpy dome, jittered sampling (open sheet)", True, sheet=True),
    # the tuning half
    Model("bunny", bunny, "tuning", "scan, fine relief (glmark2)", True),
    Model("lion", _corpus("lion"), "tuning", "carved relief (mane); one opening", True),
    Model("bunny-patch", lambda: geodesic_patch(bunny(), 0.35, (0.0, 0.0, 1.0), "bunny-patch"), "tuning",
          "open sheet cut from the bunny", True, sheet=True),
    Model("cat", lambda: glmark2_model("cat"), "tuning", "decimated, smooth; open edges (glmark2)", False),
    Model("face", _corpus("face"), "tuning", "face, smooth skin; one opening (the neck)", False),
    Model("elephant", _corpus("elephant"), "tuning", "smooth organic", False),
    Model("beetle", _corpus("beetle"), "tuning", "CAD-like, sharp creases, open borders", False),
    Model("decimated-max", _corpus("decimated-max"), "tuning", "decimated scan, non-uniform triangles", False),
    Model("fertility", _corpus("fertility"), "tuning", "scanned statue, smooth, genus 4", False),
    # the check half
    Model("armadillo", _corpus("armadillo"), "check", "scan, fine relief", True),
    Model("armadillo-patch", lambda: geodesic_patch(corpus_model("armadillo"), 0.45, (0.0, 0.0, -1.0),
                                                    "armadillo-patch"), "check",
          "open sheet cut from the armadillo", True, sheet=True),
    Model("asteroid", lambda: glmark2_model("asteroid-high"), "check", "procedural rock relief (glmark2)", True),
    Model("horse", lambda: glmark2_model("horse"), "check", "decimated, smooth (glmark2)", False),
    Model("camelhead", _corpus("camelhead"), "check", "smooth organic; one opening", False),
    Model("arm", _corpus("arm"), "check", "smooth organic", False),
    Model("screwdriver", _corpus("screwdriver"), "check", "CAD, thin parts", False),
    Model("decimated-knight", _corpus("decimated-knight"), "check", "very coarse (502 vertices)", False),
    Model("bumpy-cube", _corpus("bumpy-cube"), "check", "cube with regular bumps wider than 5 spacings", False),
]
MODELS = {m.name: m for m in MODEL_LIST}
GROUPS = ("procedural", "tuning", "check")


def names(group: str | None = None) -> list[str]:
    """The models of a group (every model when None), in catalogue order."""
    return [m.name for m in MODEL_LIST if group is None or m.group == group]


def load(name: str) -> Mesh:
    if name not in MODELS:
        raise KeyError(f"unknown model {name!r}; known: {', '.join(MODELS)}")
    return MODELS[name].make()
