"""The flat fill the peers give (Blender's Fill Holes, MeshLab's Close Holes): each hole's
boundary loop triangulated by ear clipping in its best-fit plane, with no new vertex."""

from __future__ import annotations

import numpy as np


def plane_frame(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(centroid, axes (3, 3) with rows u, v, n) of a closed polygon: n the direction of least
    variance of its vertices (the least-squares plane), signed along the polygon's area vector
    (Newell) so that the polygon runs counter-clockwise about n."""
    p = np.asarray(points, dtype=np.float64)
    c = p.mean(axis=0)
    _, _, vt = np.linalg.svd(p - c, full_matrices=False)
    u, v = vt[0], vt[1]
    n = np.cross(u, v)  # right-handed (u, v, n): a 2D area in (u, v) is the 3D area along n
    area = 0.5 * np.cross(p, np.roll(p, -1, axis=0)).sum(axis=0)
    if area @ n < 0:
        n, v = -n, -v
    return c, np.stack([u, v, n])


def signed_area_2d(xy: np.ndarray) -> float:
    x, y = xy[:, 0], xy[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _cross2(o, a, b):
    return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (b[..., 0] - o[..., 0])


def ear_clip(xy: np.ndarray) -> tuple[np.ndarray, int]:
    """Triangles (n-2, 3) of a simple counter-clockwise polygon (n, 2) by ear clipping: the
    first ear met going round (a convex corner whose triangle holds no other polygon vertex) is
    cut off, then the walk goes on from the previous corner. Returns the triangles (indices into
    ``xy``, each counter-clockwise) and how many were cut without being an ear (the projection
    of a loop that is not simple in its plane leaves no ear: the most convex corner is cut
    then, as a triangulator must close the polygon anyway)."""
    xy = np.asarray(xy, dtype=np.float64)
    n = len(xy)
    if n < 3:
        return np.zeros((0, 3), dtype=np.int64), 0
    scale = float(np.ptp(xy, axis=0).max()) or 1.0
    eps = 1e-12 * scale * scale  # an area below this is a straight corner
    idx = list(range(n))
    alive = np.ones(n, dtype=bool)
    tris, forced = [], 0
    i = 0
    while len(idx) > 3:
        m = len(idx)
        found = False
        for step in range(m):
            k = (i + step) % m
            a, b, c = idx[k - 1], idx[k], idx[(k + 1) % m]
            if _cross2(xy[a], xy[b], xy[c]) <= eps:
                continue  # reflex or straight corner
            alive[[a, b, c]] = False
            q = xy[alive]
            alive[[a, b, c]] = True
            inside = ((_cross2(xy[a], xy[b], q) >= -eps) & (_cross2(xy[b], xy[c], q) >= -eps)
                      & (_cross2(xy[c], xy[a], q) >= -eps))
            if inside.any():
                continue
            tris.append((a, b, c))
            del idx[k]
            alive[b] = False
            i = (k - 1) % len(idx)
            found = True
            break
        if not found:
            turn = [_cross2(xy[idx[k - 1]], xy[idx[k]], xy[idx[(k + 1) % m]]) for k in range(m)]
            k = int(np.argmax(turn))
            tris.append((idx[k - 1], idx[k], idx[(k + 1) % m]))
            alive[idx[k]] = False
            del idx[k]
            i = (k - 1) % len(idx)
            forced += 1
    tris.append((idx[0], idx[1], idx[2]))
    return np.asarray(tris, dtype=np.int64), forced


def fill_loop(positions: np.ndarray, loop: np.ndarray) -> tuple[np.ndarray, int]:
    """Faces (vertex rows) closing one boundary loop. ``loop`` runs as the mesh's faces direct
    its edges; the patch runs each edge the other way, so its faces are oriented like the
    mesh's."""
    ring = np.asarray(loop, dtype=np.int64)[::-1]
    p = np.asarray(positions, dtype=np.float64)[ring]
    c, axes = plane_frame(p)
    xy = (p - c) @ axes[:2].T
    tris, forced = ear_clip(xy)
    return ring[tris], forced


def flat_fill(positions: np.ndarray, loops: list) -> tuple[np.ndarray, list]:
    """New faces (K, 3) closing every loop, and per loop (triangles, corners cut without being
    an ear)."""
    faces, stats = [], []
    for lp in loops:
        f, forced = fill_loop(positions, lp)
        faces.append(f)
        stats.append((len(f), forced))
    return (np.concatenate(faces) if faces else np.zeros((0, 3), np.int64)), stats


def sample_triangles(vertices: np.ndarray, faces: np.ndarray, spacing: float, seed: int = 0) -> np.ndarray:
    """Points on the triangles at about one per (sqrt 3 / 2) spacing^2 of area (the density of a
    triangulated sampling of that spacing): uniformly random by area, a fixed seed."""
    if len(faces) == 0:
        return np.zeros((0, 3))
    t = np.asarray(vertices, dtype=np.float64)[faces]
    area = 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1)
    count = int(round(area.sum() / (0.5 * np.sqrt(3.0) * spacing * spacing)))
    if count == 0:
        return t.mean(axis=1)
    rng = np.random.default_rng(seed)
    which = rng.choice(len(faces), size=count, p=area / area.sum())
    r1, r2 = rng.random(count), rng.random(count)
    flip = r1 + r2 > 1.0
    r1[flip], r2[flip] = 1.0 - r1[flip], 1.0 - r2[flip]
    a, b, c = t[which, 0], t[which, 1], t[which, 2]
    return a + r1[:, None] * (b - a) + r2[:, None] * (c - a)
