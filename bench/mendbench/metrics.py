"""The benchmark's metrics, each usable on its own (see tests/python/test_bench_metrics.py).

All lengths are in units of the unit bounding box (largest side 1), like the paper's Table 2.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


# ---------------------------------------------------------------------------- accuracy
def closest_points_on_triangles(p, a, b, c):
    """Closest point of triangle (a, b, c) to p, row-wise (Ericson, Real-Time Collision
    Detection 5.1.5: Voronoi regions of the vertices, edges and face). All (K, 3) float64."""
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = np.einsum("ij,ij->i", ab, ap), np.einsum("ij,ij->i", ac, ap)
    bp = p - b
    d3, d4 = np.einsum("ij,ij->i", ab, bp), np.einsum("ij,ij->i", ac, bp)
    cp = p - c
    d5, d6 = np.einsum("ij,ij->i", ab, cp), np.einsum("ij,ij->i", ac, cp)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2

    out = np.empty_like(p)
    done = np.zeros(len(p), dtype=bool)

    def assign(mask, value):
        nonlocal done
        m = mask & ~done
        out[m] = value[m] if value.ndim == 2 else value
        done |= m

    with np.errstate(divide="ignore", invalid="ignore"):
        assign((d1 <= 0) & (d2 <= 0), a)                                   # vertex a
        assign((d3 >= 0) & (d4 <= d3), b)                                  # vertex b
        assign((d6 >= 0) & (d5 <= d6), c)                                  # vertex c
        v = d1 / (d1 - d3)
        assign((vc <= 0) & (d1 >= 0) & (d3 <= 0), a + v[:, None] * ab)     # edge ab
        w = d2 / (d2 - d6)
        assign((vb <= 0) & (d2 >= 0) & (d6 <= 0), a + w[:, None] * ac)     # edge ac
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        assign((va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0), b + w[:, None] * (c - b))  # bc
        # face region: project p onto the plane (exact 0 for a point on an axis-aligned plane,
        # where barycentric reconstruction would leave rounding residue)
        nrm = np.cross(ab, ac)
        t = np.einsum("ij,ij->i", ap, nrm) / np.einsum("ij,ij->i", nrm, nrm)
        face = p - t[:, None] * nrm
    rest = ~done
    out[rest] = face[rest]
    # degenerate triangles (zero area) leave NaN on the face branch: fall back to vertices
    bad = ~np.isfinite(out).all(axis=1)
    if bad.any():
        cand = np.stack([a[bad], b[bad], c[bad]], 1)
        k = np.argmin(np.linalg.norm(cand - p[bad, None], axis=2), axis=1)
        out[bad] = cand[np.arange(len(k)), k]
    return out


class TriangleDistance:
    """Exact unsigned distance from points to a triangle mesh.

    Candidates come from k-d trees over triangle centroids. With R = the largest
    centroid-to-vertex distance of the triangles in a tree, every point of such a triangle
    lies within R of its centroid, so a triangle at distance <= d from q has its centroid within
    d + R of q. Taking d as the exact distance to the triangle of q's nearest centroid (an upper
    bound of the true distance), the ball of radius d + R around q holds every triangle that
    can be nearest: the minimum over that ball is exact. Triangles are bucketed by their R
    (a few big triangles must not inflate every ball), one tree and one R per bucket."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray):
        self.v = np.asarray(vertices, dtype=np.float64)
        self.f = np.asarray(faces, dtype=np.int64)
        tri = self.v[self.f]
        self.centroids = tri.mean(axis=1)
        reach = np.linalg.norm(tri - self.centroids[:, None], axis=2).max(axis=1)
        self.reach = float(reach.max())
        self.tree = cKDTree(self.centroids)
        edges = np.median(reach) * np.array([2.0, 8.0, 32.0])
        level = np.searchsorted(edges, reach)
        self.buckets = []
        for k in np.unique(level):
            ids = np.flatnonzero(level == k)
            self.buckets.append((ids, cKDTree(self.centroids[ids]), float(reach[ids].max())))

    def _pairs(self, q, t):
        tri = self.v[self.f[t]]
        cp = closest_points_on_triangles(q, tri[:, 0], tri[:, 1], tri[:, 2])
        return np.linalg.norm(q - cp, axis=1)

    def __call__(self, points: np.ndarray, chunk: int = 20000) -> np.ndarray:
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        out = np.empty(len(points))
        for s in range(0, len(points), chunk):
            q = points[s:s + chunk]
            _, nearest = self.tree.query(q)
            upper = self._pairs(q, nearest)
            best = upper.copy()
            for ids, tree, reach in self.buckets:
                cand = tree.query_ball_point(q, upper + reach + 1e-12)
                counts = np.fromiter((len(c) for c in cand), dtype=np.int64, count=len(q))
                qi = np.repeat(np.arange(len(q)), counts)
                ti = ids[np.fromiter((t for c in cand for t in c), dtype=np.int64,
                                     count=int(counts.sum()))]
                step = 1_000_000
                for k in range(0, len(qi), step):
                    d = self._pairs(q[qi[k:k + step]], ti[k:k + step])
                    np.minimum.at(best, qi[k:k + step], d)
            out[s:s + chunk] = best
        return out


# ---------------------------------------------------------------------------- sampling
def mean_spacing(points: np.ndarray) -> float:
    """Mean distance of a point to its nearest neighbour."""
    d, _ = cKDTree(points).query(points, k=2)
    return float(d[:, 1].mean())


def coverage(removed: np.ndarray, added: np.ndarray, radius: float) -> float:
    """Fraction of the removed true vertices with an added point within ``radius``."""
    if len(removed) == 0:
        return float("nan")
    if len(added) == 0:
        return 0.0
    d, _ = cKDTree(added).query(removed, distance_upper_bound=radius)
    return float(np.mean(d <= radius))


# ---------------------------------------------------------------------------- detail
def local_quadric_rms(cloud: np.ndarray, centres: np.ndarray, radius: float,
                      tree: cKDTree | None = None, min_points: int = 10) -> np.ndarray:
    """Per centre: the RMS residual of a quadric z = a u^2 + b uv + c v^2 + d u + e v + f
    least-squares fitted to the points of ``cloud`` within ``radius``, in the local PCA frame
    (w along the smallest eigenvector). NaN where fewer than ``min_points`` neighbours."""
    tree = cKDTree(cloud) if tree is None else tree
    out = np.full(len(centres), np.nan)
    for i, nb in enumerate(tree.query_ball_point(centres, radius)):
        if len(nb) < min_points:
            continue
        x = cloud[nb] - cloud[nb].mean(axis=0)
        _, vec = np.linalg.eigh(x.T @ x)
        u, v, w = x @ vec[:, 1], x @ vec[:, 2], x @ vec[:, 0]
        a = np.stack([u * u, u * v, v * v, u, v, np.ones_like(u)], axis=1)
        coef, *_ = np.linalg.lstsq(a, w, rcond=None)
        r = w - a @ coef
        out[i] = np.sqrt(np.mean(r * r))
    return out


def roughness(cloud: np.ndarray, centres: np.ndarray, radius: float) -> float:
    """RMS over the centres of :func:`local_quadric_rms` (NaN centres ignored)."""
    if len(centres) == 0:
        return float("nan")
    r = local_quadric_rms(cloud, centres, radius)
    r = r[np.isfinite(r)]
    return float(np.sqrt(np.mean(r * r))) if len(r) else float("nan")


def well_inside(points: np.ndarray, input_tree: cKDTree, margin: float) -> np.ndarray:
    """Mask of points farther than ``margin`` from every remaining input point."""
    if len(points) == 0:
        return np.zeros(0, dtype=bool)
    d, _ = input_tree.query(points)
    return d > margin


def detail_ratio(input_points, added, removed, spacing, window=5.0, margin=2.0,
                 input_tree=None):
    """Roughness of the added points at those well inside the holes, over the roughness of the
    removed true vertices at those well inside the holes; quadrics fitted within ``window``
    spacings to the added (resp. removed) points only; "well inside" = farther than ``margin``
    spacings from the input. Returns (ratio, rough_added, rough_true, n_added_in, n_true_in)."""
    input_tree = cKDTree(input_points) if input_tree is None else input_tree
    radius = window * spacing
    ca = added[well_inside(added, input_tree, margin * spacing)]
    ct = removed[well_inside(removed, input_tree, margin * spacing)]
    # the fits see only the added (resp. removed) points: a seam at the hole's rim or the
    # input's own relief must not count as generated detail
    ra = roughness(added, ca, radius) if len(ca) else float("nan")
    rt = roughness(removed, ct, radius) if len(ct) else float("nan")
    ratio = ra / rt if np.isfinite(ra) and np.isfinite(rt) and rt > 0 else float("nan")
    return ratio, ra, rt, int(len(ca)), int(len(ct))


# ---------------------------------------------------------------------------- integrity
def input_integrity(input_points: np.ndarray, output_points: np.ndarray) -> tuple[int, int]:
    """(lost, moved): input rows missing from the output (it has fewer than N rows) and input
    rows whose output row (same index, first N rows) differs in any bit."""
    n = len(input_points)
    m = min(n, len(output_points))
    lost = n - m
    a = np.ascontiguousarray(input_points[:m], dtype=np.float32)
    b = np.ascontiguousarray(np.asarray(output_points)[:m], dtype=np.float32)
    moved = int(np.count_nonzero((a.view(np.uint32) != b.view(np.uint32)).any(axis=1)))
    return int(lost), moved


# ---------------------------------------------------------------------------- everything
def in_cut_holes(points: np.ndarray, truth_tree: cKDTree, removed_mask: np.ndarray) -> np.ndarray:
    """Mask of points whose nearest vertex of the complete mesh is a removed one."""
    if len(points) == 0:
        return np.zeros(0, dtype=bool)
    _, idx = truth_tree.query(points)
    return removed_mask[idx]


def area_weights(added: np.ndarray, inp: np.ndarray, k: int = 8) -> np.ndarray:
    """Surface area each added point stands for, up to a constant: r_k^2, r_k its distance to
    its k-th nearest neighbour among the input and the added points (the surface once over).
    A method that puts its points closer together near the rim (Poisson's octree is finest
    next to the data: half its vertices in a hole lie within 2 spacings of the input, against a
    fifth of Mend's) would otherwise weight its mean towards the rim, where every method is
    accurate."""
    if len(added) == 0:
        return np.zeros(0)
    cloud = np.concatenate([inp, added])
    d, _ = cKDTree(cloud).query(added, k=min(k + 1, len(cloud)))
    return np.square(np.atleast_2d(d)[:, -1])


def score(cut, output_positions, filled, spacing=None, dist=None, truth_tree=None) -> dict:
    """All metrics of one completion of one cut (see the README's protocol)."""
    mesh = cut.mesh
    inp = cut.input_positions.astype(np.float64)
    spacing = mean_spacing(inp) if spacing is None else spacing
    dist = TriangleDistance(mesh.vertices, mesh.faces) if dist is None else dist
    truth_tree = cKDTree(mesh.vertices) if truth_tree is None else truth_tree
    out = np.asarray(output_positions)
    lost, moved = input_integrity(cut.input_positions, out)
    filled = np.asarray(filled).astype(bool).reshape(-1)
    added_all = out[filled].astype(np.float64) if len(filled) == len(out) else out[len(inp):]
    removed_mask = np.zeros(len(mesh.vertices), dtype=bool)
    removed_mask[cut.removed] = True
    finite = np.isfinite(added_all).all(axis=1)
    inside = np.zeros(len(added_all), dtype=bool)
    inside[finite] = in_cut_holes(added_all[finite], truth_tree, removed_mask)
    added = added_all[inside]
    removed = cut.removed_positions
    err = dist(added) if len(added) else np.zeros(0)
    input_tree = cKDTree(inp)
    ratio, ra, rt, na, nt = detail_ratio(inp, added, removed, spacing, input_tree=input_tree)
    return {
        "added": int(len(added)),
        "added_outside_cut_holes": int((~inside).sum()),
        "added_non_finite": int((~finite).sum()),
        "removed": int(len(removed)),
        "max_error": float(err.max()) if len(err) else float("nan"),
        "mean_error": float(err.mean()) if len(err) else float("nan"),
        # the mean over the filled surface rather than over the points (see area_weights)
        "mean_error_area": float(np.average(err, weights=area_weights(added, inp))) if len(err) else float("nan"),
        "coverage": coverage(removed, added, 2.0 * spacing),
        "density_ratio": len(added) / len(removed) if len(removed) else float("nan"),
        "detail_ratio": ratio,
        "roughness_added": ra,
        "roughness_true": rt,
        "detail_centres_added": na,
        "detail_centres_true": nt,
        "lost": lost,
        "moved": moved,
        "spacing": spacing,
        "_errors": err,
        "_added": added,
    }
