"""The benchmark's metrics, each usable on its own (see tests/python/test_bench_metrics.py).

All lengths are in units of the unit bounding box (largest side 1), like the paper's Table 2.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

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
def median_spacing(points: np.ndarray) -> float:
    """Median distance of a point to its nearest other point: the benchmark's spacing S, taken
    on the complete model's vertices (robust to the few sparse regions of a decimated mesh)."""
    d, _ = cKDTree(points).query(points, k=2)
    return float(np.median(d[:, 1]))


def mean_spacing(points: np.ndarray) -> float:
    """Mean distance of a point to its nearest neighbour."""
    d, _ = cKDTree(points).query(points, k=2)
    return float(d[:, 1].mean())


def coverage(removed: np.ndarray, added: np.ndarray, radius) -> float:
    """Fraction of the removed true vertices with an added point within ``radius`` (a number,
    or one per removed vertex)."""
    if len(removed) == 0:
        return float("nan")
    if len(added) == 0:
        return 0.0
    radius = np.broadcast_to(np.asarray(radius, dtype=float), (len(removed),))
    d, _ = cKDTree(added).query(removed, distance_upper_bound=float(radius.max()))
    return float(np.mean(d <= radius))


def input_spacing(points: np.ndarray, input_tree: cKDTree, input_nearest: np.ndarray, k: int = 8) -> np.ndarray:
    """The input's own spacing around each point: the mean nearest-neighbour distance of the k
    input points nearest it."""
    _, idx = input_tree.query(points, k=min(k, len(input_nearest)))
    return input_nearest[np.atleast_2d(idx).reshape(len(points), -1)].mean(axis=1)


def to_cover(removed: np.ndarray, input_tree: cKDTree, input_nearest: np.ndarray, spacing: float):
    """The removed vertices that the input does not already cover at its own density: farther
    than 2 s from every input point, s the larger of S and the input's spacing around them
    (input_spacing). Returns them and their 2 s. None of a hole's vertices is when the cut left
    no gap wider than the input's own sampling there (a few dense vertices taken out of a sparse
    region, or a hole under two spacings across): there is nothing to fill."""
    reach = 2.0 * np.maximum(spacing, input_spacing(removed, input_tree, input_nearest)) if len(removed) else np.zeros(0)
    d, _ = input_tree.query(removed) if len(removed) else (np.zeros(0), None)
    keep = d > reach
    return removed[keep], reach[keep]


def covered(removed, added, input_tree, input_nearest, spacing) -> tuple[float, bool]:
    """(coverage, whether there was a gap to cover): the fraction of to_cover's vertices with an
    added point within their 2 s; 1 when the cut left no gap."""
    need, reach = to_cover(removed, input_tree, input_nearest, spacing)
    if len(need) == 0:
        return 1.0, False
    return coverage(need, added, reach), True


# ---------------------------------------------------------------------------- local quadrics
@dataclass
class QuadricFits:
    """Per centre: a least-squares quadric height field h = f(u, v) over the points of a cloud
    within a radius, in a local frame (origin, axes: columns u, v, w with w the normal).
    Coefficients are in units of the radius: f = c0 U^2 + c1 UV + c2 V^2 + c3 U + c4 V + c5
    with U = u / radius, V = v / radius. ``valid`` is False where fewer than ``min_points``
    points lie in the window."""

    valid: np.ndarray
    origin: np.ndarray
    axes: np.ndarray
    coef: np.ndarray
    rms: np.ndarray
    radius: float

    def height(self, x: np.ndarray) -> np.ndarray:
        """Signed height of x[i] above quadric i (NaN where not valid)."""
        loc = np.einsum("kj,kjl->kl", x - self.origin, self.axes)
        out = loc[:, 2] - (_design(loc[:, 0] / self.radius, loc[:, 1] / self.radius) * self.coef).sum(1)
        return np.where(self.valid, out, np.nan)

    def value(self, x: np.ndarray) -> np.ndarray:
        """Height of quadric i itself over the (u, v) of x[i], along the frame's normal."""
        loc = np.einsum("kj,kjl->kl", x - self.origin, self.axes)
        out = (_design(loc[:, 0] / self.radius, loc[:, 1] / self.radius) * self.coef).sum(1)
        return np.where(self.valid, out, np.nan)


def _design(u, v):
    return np.stack([u * u, u * v, v * v, u, v, np.ones_like(u)], axis=-1)


def fit_quadrics(cloud: np.ndarray, centres: np.ndarray, radius: float, tree: cKDTree | None = None,
                 frames: QuadricFits | None = None, orient: np.ndarray | None = None,
                 min_points: int = 12, chunk: int = 2000) -> QuadricFits:
    """Quadric height fields of ``cloud`` around each centre (its points within ``radius``).

    The frame is the window's own (origin its centroid, axes its principal directions, w along
    the smallest) unless ``frames`` gives one per centre (the low-pass error fits the truth in
    the output's frame). ``orient`` (one vector per centre) flips w to agree with it, so that a
    bump is positive on every window."""
    cloud = np.asarray(cloud, dtype=np.float64)
    centres = np.asarray(centres, dtype=np.float64).reshape(-1, 3)
    k = len(centres)
    tree = cKDTree(cloud) if tree is None else tree
    valid = np.zeros(k, dtype=bool)
    origin = np.zeros((k, 3))
    axes = np.tile(np.eye(3), (k, 1, 1))
    coef = np.zeros((k, 6))
    rms = np.full(k, np.nan)
    for s in range(0, k, chunk):
        ids = np.arange(s, min(k, s + chunk))
        lists = tree.query_ball_point(centres[ids], radius)
        counts = np.fromiter((len(x) for x in lists), dtype=np.int64, count=len(ids))
        ok = counts >= min_points
        if not ok.any():
            continue
        ids, counts = ids[ok], counts[ok]
        flat = np.fromiter(itertools.chain.from_iterable(lists[ok]), dtype=np.int64, count=int(counts.sum()))
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        owner = np.repeat(np.arange(len(ids)), counts)
        x = cloud[flat]
        if frames is None:
            o = np.add.reduceat(x, starts) / counts[:, None]
            d = x - o[owner]
            cov = np.add.reduceat(d[:, :, None] * d[:, None, :], starts)
            _, vec = np.linalg.eigh(cov)
            ax = vec[:, :, [2, 1, 0]]  # u, v: the largest directions; w: the smallest
        else:
            o, ax = frames.origin[ids], frames.axes[ids]
            keep_frame = frames.valid[ids]
            d = x - o[owner]
        if orient is not None:
            flip = np.einsum("kj,kj->k", ax[:, :, 2], orient[ids]) < 0
            ax[flip, :, 2] *= -1
            ax[flip, :, 1] *= -1
        loc = np.einsum("nj,njl->nl", d, ax[owner])
        m = _design(loc[:, 0] / radius, loc[:, 1] / radius)
        ata = np.add.reduceat(m[:, :, None] * m[:, None, :], starts)
        atb = np.add.reduceat(m * loc[:, 2:3], starts)
        ridge = 1e-12 * np.trace(ata, axis1=1, axis2=2)[:, None, None] * np.eye(6)
        c = np.linalg.solve(ata + ridge, atb[:, :, None])[:, :, 0]
        res = loc[:, 2] - (m * c[owner]).sum(1)
        v = np.ones(len(ids), dtype=bool) if frames is None else keep_frame
        valid[ids], origin[ids], axes[ids], coef[ids] = v, o, ax, c
        rms[ids] = np.where(v, np.sqrt(np.add.reduceat(res * res, starts) / counts), np.nan)
    return QuadricFits(valid, origin, axes, coef, rms, float(radius))


def roughness(cloud: np.ndarray, centres: np.ndarray, radius: float, tree=None) -> float:
    """RMS over the centres of the quadric residual RMS of ``cloud`` within ``radius``
    (centres with too few points ignored); NaN when there is none."""
    if len(centres) == 0:
        return float("nan")
    r = fit_quadrics(cloud, centres, radius, tree).rms
    r = r[np.isfinite(r)]
    return float(np.sqrt(np.mean(r * r))) if len(r) else float("nan")


def relief(cloud: np.ndarray, points: np.ndarray, radius: float, tree=None, orient=None) -> np.ndarray:
    """Relief of each point: its height above the quadric of ``cloud`` within ``radius`` around
    it (the point's own set: the surface's curvature fitted away, detail and noise left)."""
    if len(points) == 0:
        return np.zeros(0)
    return fit_quadrics(cloud, points, radius, tree, orient=orient).height(np.asarray(points, float))


def core(points: np.ndarray, input_tree: cKDTree, depth: float, least: int) -> np.ndarray:
    """Mask of the points farther than ``depth`` from the input (the hole's core); where fewer
    than ``least`` are, the farther half of the points instead."""
    if len(points) == 0:
        return np.zeros(0, dtype=bool)
    gap, _ = input_tree.query(points)
    mask = gap > depth
    return mask if mask.sum() >= least else gap >= np.quantile(gap, 0.5)


def lowpass_error(added, output, truth, radius, output_tree=None, truth_tree=None) -> float:
    """Mean over the added points of |f_out - f_true| at the point: f_out the quadric of the
    output's points within ``radius`` (its own frame), f_true the quadric of the true vertices
    within ``radius`` fitted in that same frame. Relief shorter than the radius is fitted away
    from both, so detail of random phase does not raise it; a shape error does."""
    if len(added) == 0:
        return float("nan")
    out_fit = fit_quadrics(output, added, radius, output_tree)
    true_fit = fit_quadrics(truth, added, radius, truth_tree, frames=out_fit)
    d = np.abs(out_fit.value(added) - true_fit.value(added))
    d = d[np.isfinite(d)]
    return float(d.mean()) if len(d) else float("nan")


def w1_distance(fill: np.ndarray, true: np.ndarray, floor: float) -> float:
    """Wasserstein-1 distance of two samples (their quantile functions at 201 levels), over the
    true sample's standard deviation (at least ``floor``). NaN when either has under 5 values."""
    fill, true = fill[np.isfinite(fill)], true[np.isfinite(true)]
    if len(fill) < 5 or len(true) < 5:
        return float("nan")
    q = np.linspace(0.0, 1.0, 201)
    return float(np.mean(np.abs(np.quantile(fill, q) - np.quantile(true, q))) / max(true.std(), floor))


LAGS = (1, 2, 3, 4)


def semivariogram(points: np.ndarray, values: np.ndarray, spacing: float, lags=LAGS) -> list:
    """gamma(k) = 1/2 mean (r_i - r_j)^2 over the point pairs whose distance is within half a
    spacing of k spacings, for each lag k (NaN where no pair is)."""
    ok = np.isfinite(values)
    points, values = points[ok], values[ok]
    if len(points) < 10:
        return [float("nan")] * len(lags)
    pairs = cKDTree(points).query_pairs((max(lags) + 0.5) * spacing, output_type="ndarray")
    if len(pairs) == 0:
        return [float("nan")] * len(lags)
    d = np.linalg.norm(points[pairs[:, 0]] - points[pairs[:, 1]], axis=1) / spacing
    diff2 = (values[pairs[:, 0]] - values[pairs[:, 1]]) ** 2
    out = []
    for k in lags:
        m = np.abs(d - k) <= 0.5
        out.append(float(0.5 * diff2[m].mean()) if m.any() else float("nan"))
    return out


def spectrum_distance(fill: list, true: list, floor: float) -> float:
    """Mean over the lags of |log gamma_fill - log gamma_true| (each at least ``floor``)."""
    f, t = np.asarray(fill, float), np.asarray(true, float)
    ok = np.isfinite(f) & np.isfinite(t)
    if not ok.any():
        return float("nan")
    return float(np.mean(np.abs(np.log(np.maximum(f[ok], floor)) - np.log(np.maximum(t[ok], floor)))))


def shuffled_relief(mesh, cut, spacing: float, seed: int = 0) -> np.ndarray:
    """The removed vertices with the true relief of the hole's core permuted among the core's
    points: each core vertex moves along its quadric's normal by another core vertex's relief
    instead of its own. The right distribution of relief with a phase unrelated to the truth:
    the calibration of the phase-free scores (and about the oracle bound's error)."""
    removed = cut.removed_positions.astype(np.float64)
    inp_tree = cKDTree(cut.input_positions.astype(np.float64))
    mask = core(removed, inp_tree, 5.0 * spacing, 10)
    pts = removed[mask]
    fits = fit_quadrics(removed, pts, 5.0 * spacing, orient=mesh.normals[cut.removed[mask]])
    r = fits.height(pts)
    ok = np.isfinite(r)
    rng = np.random.default_rng(seed)
    perm = r[ok][rng.permutation(int(ok.sum()))]
    normal = fits.axes[:, :, 2]
    moved = pts.copy()
    moved[ok] += (perm - r[ok])[:, None] * normal[ok]
    out = removed.copy()
    out[mask] = moved
    return out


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
    next to the data) would otherwise weight its mean towards the rim, where every method is
    accurate."""
    if len(added) == 0:
        return np.zeros(0)
    cloud = np.concatenate([inp, added])
    d, _ = cKDTree(cloud).query(added, k=min(k + 1, len(cloud)))
    return np.square(np.atleast_2d(d)[:, -1])


DEPTH_BINS = (0.0, 2.0, 4.0, 8.0, np.inf)  # depth bands (distance to the input, in spacings)
# Holes deeper than this many spacings (the smooth patch's finest support, 6 S) are "large":
# only the patch's coarse levels reach past their half depth (issue #22 item 4).
LARGE_HOLE_DEPTH = 6.0


def depth_profile(gap: np.ndarray, err: np.ndarray, hole_of: np.ndarray, holes: int, least_depth: float):
    """(mean error at half depth, mean error deep, large holes) over the holes at least
    `least_depth` deep. Per hole, a point's depth t is its distance to the input (`gap`) over
    that of the hole's deepest added point: half depth 0.375 <= t <= 0.625, deep t > 0.75.
    NaNs where no hole is that deep."""
    half, deep, large = [], [], 0
    for h in range(holes):
        sel = hole_of == h
        if not sel.any() or gap[sel].max() < least_depth:
            continue
        large += 1
        t = gap[sel] / gap[sel].max()
        half.append(err[sel][(t >= 0.375) & (t <= 0.625)])
        deep.append(err[sel][t > 0.75])
    half = np.concatenate(half) if half else np.zeros(0)
    deep = np.concatenate(deep) if deep else np.zeros(0)
    return (float(half.mean()) if len(half) else float("nan"), float(deep.mean()) if len(deep) else float("nan"), large)


class Truth:
    """What scoring needs of a complete model, built once per model: the mesh, its spacing S,
    exact distances to it, a k-d tree of its vertices and its border vertices."""

    def __init__(self, mesh, distance: TriangleDistance | None = None):
        self.mesh = mesh
        self.spacing = median_spacing(mesh.vertices)
        self.distance = TriangleDistance(mesh.vertices, mesh.faces) if distance is None else distance
        self.tree = cKDTree(mesh.vertices)
        from .mesh import boundary_vertices  # noqa: PLC0415

        self.border = boundary_vertices(mesh.faces, len(mesh.vertices))
        self.vertex_area = vertex_areas(mesh.vertices, mesh.faces)


def vertex_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Each vertex's share of the surface: a third of the area of every triangle it is a corner of."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    area = 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)
    out = np.zeros(len(v))
    for c in range(3):
        np.add.at(out, f[:, c], area / 3.0)
    return out


#: the ring whose density a hole's patch is held to: kept vertices within this many hole radii of
#: the hole's removed vertices (and at least RING_MIN_SPACINGS spacings)
RING_RADII, RING_MIN_SPACINGS = 0.5, 3.0


def local_density_ratios(cut, truth, hole_of_added: np.ndarray, input_tree: cKDTree) -> list:
    """Per cut hole: the points added in it over the points its true area calls for at the density
    of the input around it (the kept vertices within RING_RADII hole radii: count over their
    vertex area). Unlike added / removed, this does not hold a fill to a hole whose inside was
    sampled sparser than its surroundings (a decimated mesh's large flat triangles).
    ``input_tree``: over the input rows (the kept vertices, in ``cut.keep``'s order)."""
    mesh = cut.mesh
    kept = np.asarray(cut.keep)
    kept_tree = input_tree if len(kept) else None
    reach = max(RING_RADII * cut.radius, RING_MIN_SPACINGS * truth.spacing)
    out = []
    for h in range(len(cut.seeds)):
        removed = cut.removed[cut.hole_of_removed == h]
        area = float(truth.vertex_area[removed].sum())
        if kept_tree is None or not len(removed) or area <= 0:
            out.append(float("nan"))
            continue
        ring = np.unique(np.concatenate([np.asarray(x, dtype=np.int64) for x in
                                         kept_tree.query_ball_point(mesh.vertices[removed], reach)] + [np.zeros(0, np.int64)]))
        ring_area = float(truth.vertex_area[kept[ring]].sum())
        if not len(ring) or ring_area <= 0:
            out.append(float("nan"))
            continue
        expected = area * len(ring) / ring_area
        out.append(int(np.count_nonzero(hole_of_added == h)) / expected)
    return out


def score(cut, output_positions, filled, truth: Truth | None = None, whole_surface: bool = False,
          dist: TriangleDistance | None = None) -> dict:
    """Every score of one completion of one cut (see the README's protocol). Lengths are in box
    units; S = the truth's spacing, rho = 5 S the window of the local quadrics. A method that
    returns a whole surface (Poisson) has no points "away from the holes" or "beyond the
    border" to count: those are None for it."""
    mesh = cut.mesh
    truth = Truth(mesh, dist) if truth is None else truth
    s = truth.spacing
    rho = 5.0 * s
    inp = cut.input_positions.astype(np.float64)
    out = np.asarray(output_positions)
    lost, moved = input_integrity(cut.input_positions, out)
    filled = np.asarray(filled).astype(bool).reshape(-1)
    added_all = out[filled].astype(np.float64) if len(filled) == len(out) else out[len(inp):].astype(np.float64)
    finite = np.isfinite(added_all).all(axis=1)
    added_all = added_all[finite]
    removed_mask = np.zeros(len(mesh.vertices), dtype=bool)
    removed_mask[cut.removed] = True
    _, nearest = truth.tree.query(added_all) if len(added_all) else (None, np.zeros(0, np.int64))
    inside = removed_mask[nearest]
    added = added_all[inside]
    removed = cut.removed_positions
    input_tree = cKDTree(inp)
    err = truth.distance(added) if len(added) else np.zeros(0)

    # added away from the cut holes: farther than 3 S from every removed vertex and not scored as
    # a fill of them (their nearest true vertex is not a removed one). Those next to
    # the model's own border (its nearest true vertex a border vertex) fill one of the model's
    # own openings or lie beyond an open sheet's border: counted apart, as "beyond the border"
    # when they are off the surface (> S / 2), not as phantom surface.
    if whole_surface or not len(added_all):
        away = np.zeros((0, 3))
        beyond = None if whole_surface else 0
    else:
        near_removed, _ = cKDTree(removed).query(added_all)
        far = near_removed >= 3.0 * s
        at_border = truth.border[nearest]
        away = added_all[far & ~inside & ~at_border]
        rest = ~inside & at_border
        beyond = int(np.count_nonzero(truth.distance(added_all[rest]) > 0.5 * s)) if rest.any() else 0
    away_err = truth.distance(away) if len(away) else np.zeros(0)
    input_nearest = input_tree.query(inp, k=2)[0][:, 1]
    cov, _ = covered(removed, added, input_tree, input_nearest, s)
    per_hole_cov, per_hole_gap = [], []
    for h in range(len(cut.seeds)):
        c_h, gap = covered(removed[cut.hole_of_removed == h], added, input_tree, input_nearest, s)
        per_hole_cov.append(c_h)
        per_hole_gap.append(gap)
    per_hole_density = []
    if len(added):
        _, hole_of_added = cKDTree(removed).query(added)
        hole_of_added = cut.hole_of_removed[hole_of_added]
    else:
        hole_of_added = np.zeros(0, np.int64)
    for h in range(len(cut.seeds)):
        per_hole_density.append(int(np.count_nonzero(hole_of_added == h)) / max(1, int(np.count_nonzero(cut.hole_of_removed == h))))

    # phase-free scores. The truth's relief and roughness are measured on the removed vertices
    # alone, as the fill's are on the added points alone, so that the truth itself scores 0 / 1.
    core_mask = core(removed, input_tree, rho, 10)
    true_core, true_orient = removed[core_mask], mesh.normals[cut.removed[core_mask]]
    removed_tree = cKDTree(removed)
    rt = relief(removed, true_core, rho, removed_tree, orient=true_orient)
    rough_true = roughness(removed, true_core, rho, removed_tree)
    if len(added):
        out_cloud = np.concatenate([inp, added_all])
        add_core_mask = core(added, input_tree, rho, 10)
        add_core = added[add_core_mask]
        rms_core = float(np.sqrt(np.mean(err[add_core_mask] ** 2)))
        _, nv = truth.tree.query(add_core)
        added_tree = cKDTree(added)
        rf = relief(added, add_core, rho, added_tree, orient=mesh.normals[nv])
        rough_fill = roughness(added, true_core, rho, added_tree)
        lowpass = lowpass_error(added, out_cloud, mesh.vertices, rho, truth_tree=truth.tree)
        relief_w1 = w1_distance(rf, rt, 0.01 * s)
        g_fill, g_true = semivariogram(add_core, rf, s), semivariogram(true_core, rt, s)
        spectrum = spectrum_distance(g_fill, g_true, (0.01 * s) ** 2)
        d_add, _ = added_tree.query(removed)
        recall = float(np.mean(d_add <= s))
        precision = float(np.mean(err <= s))
        gap, _ = input_tree.query(added)
        depth = np.digitize(gap / s, DEPTH_BINS[1:-1])
        by_depth = [float(err[depth == b].mean()) if (depth == b).any() else float("nan")
                    for b in range(len(DEPTH_BINS) - 1)]
        half_depth, deep, large = depth_profile(gap, err, hole_of_added, len(cut.seeds), LARGE_HOLE_DEPTH * s)
    else:
        half_depth = deep = float("nan")
        large = 0
        rough_fill = lowpass = relief_w1 = spectrum = rms_core = float("nan")
        recall = precision = 0.0
        g_fill, g_true = [float("nan")] * len(LAGS), semivariogram(true_core, rt, s)
        by_depth = [float("nan")] * (len(DEPTH_BINS) - 1)
    f_score = 2 * precision * recall / (precision + recall) if precision + recall > 0 else 0.0
    rt_ok = rt[np.isfinite(rt)]
    return {
        "added": int(len(added)),
        "added_outside_cut_holes": int((~inside).sum()),
        "added_non_finite": int((~finite).sum()),
        "removed": int(len(removed)),
        "max_error": float(err.max()) if len(err) else float("nan"),
        "mean_error": float(err.mean()) if len(err) else float("nan"),
        "rms_error": float(np.sqrt(np.mean(err * err))) if len(err) else float("nan"),
        "rms_error_core": rms_core,
        # the mean over the filled surface rather than over the points (see area_weights)
        "mean_error_area": float(np.average(err, weights=area_weights(added, inp))) if len(err) else float("nan"),
        "error_by_depth": by_depth,
        # over the holes deeper than LARGE_HOLE_DEPTH spacings (depth_profile)
        "error_half_depth": half_depth,
        "error_deep": deep,
        "large_holes": large,
        "coverage": cov,
        "coverage_per_hole": per_hole_cov,
        "gap_per_hole": per_hole_gap,
        "density_ratio": len(added) / len(removed) if len(removed) else float("nan"),
        "density_per_hole": per_hole_density,
        # added over what the hole's true area calls for at the density of the input around it
        "density_local_per_hole": local_density_ratios(cut, truth, hole_of_added, input_tree),
        "detail_ratio": rough_fill / max(rough_true, 0.01 * s) if np.isfinite(rough_fill) else float("nan"),
        "roughness_added": rough_fill,
        "roughness_true": rough_true,
        "lowpass_error": lowpass,
        "relief_distance": relief_w1,
        "spectrum_distance": spectrum,
        "semivariogram_fill": g_fill,
        "semivariogram_true": g_true,
        "relief_true_std": float(rt_ok.std()) if len(rt_ok) else float("nan"),
        "core_true": int(len(true_core)),
        "precision": precision,
        "recall": recall,
        "f_score": f_score,
        "away": None if whole_surface else int(len(away)),
        "away_mean_distance": float(away_err.mean()) if len(away_err) else float("nan"),
        "phantom": None if whole_surface else int(np.count_nonzero(away_err > 2.0 * s)),
        "beyond_border": beyond,
        "lost": lost,
        "moved": moved,
        "spacing": s,
        "_errors": err,
        "_added": added,
    }
