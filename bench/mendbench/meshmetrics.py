"""Scores of a filled mesh, computed here from the vertices and faces alone (none of Mend's own
checks): open edges, non-manifold and inconsistently oriented edges, patch triangles crossing
the mesh, triangle angles, and whether the input came through unchanged. Angles in degrees."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .meshcut import directed_edges, edge_keys


def edge_counts(faces: np.ndarray, n_vertices: int) -> tuple[np.ndarray, np.ndarray]:
    """(sorted undirected edge keys lo * n + hi, number of faces using each)."""
    return np.unique(edge_keys(np.asarray(faces, np.int64), n_vertices), return_counts=True)


def open_edges(faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """Keys of the edges used by exactly one face."""
    keys, counts = edge_counts(faces, n_vertices)
    return keys[counts == 1]


def non_manifold_edges(faces: np.ndarray, n_vertices: int) -> int:
    """Edges used by more than two faces."""
    _, counts = edge_counts(faces, n_vertices)
    return int(np.count_nonzero(counts > 2))


def inconsistent_edges(faces: np.ndarray, n_vertices: int) -> int:
    """Edges that two faces run in the same direction (their orientations disagree)."""
    d = directed_edges(np.asarray(faces, np.int64))
    keys = d[:, 0] * np.int64(n_vertices) + d[:, 1]
    _, counts = np.unique(keys, return_counts=True)
    return int(np.count_nonzero(counts > 1))


def triangle_angles(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F, 3) corner angles in degrees (0 at a corner of a degenerate triangle)."""
    t = np.asarray(vertices, dtype=np.float64)[np.asarray(faces, np.int64)]
    out = np.zeros((len(t), 3))
    for k in range(3):
        a = t[:, (k + 1) % 3] - t[:, k]
        b = t[:, (k + 2) % 3] - t[:, k]
        la, lb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
        ok = (la > 0) & (lb > 0)
        cos = np.einsum("ij,ij->i", a[ok], b[ok]) / (la[ok] * lb[ok])
        out[ok, k] = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    return out


def _segment_hits(p, q, a, b, c, tol=1e-9) -> np.ndarray:
    """Row-wise: does segment p-q cross triangle (a, b, c) in both one's and the other's
    interior (Moller-Trumbore; touching within ``tol`` of a boundary and a segment in the
    triangle's plane do not count)."""
    d = q - p
    e1, e2 = b - a, c - a
    h = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, h)
    scale = np.linalg.norm(d, axis=1) * np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1)
    ok = np.abs(det) > 1e-12 * np.maximum(scale, 1e-300)
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = p - a
    u = np.einsum("ij,ij->i", s, h) * inv
    qv = np.cross(s, e1)
    v = np.einsum("ij,ij->i", d, qv) * inv
    t = np.einsum("ij,ij->i", e2, qv) * inv
    return ok & (u > tol) & (v > tol) & (u + v < 1.0 - tol) & (t > tol) & (t < 1.0 - tol)


def triangles_intersect(t1: np.ndarray, t2: np.ndarray) -> np.ndarray:
    """Row-wise: do triangles t1[i] and t2[i] ((K, 3, 3) each) intersect? For triangles in
    different planes the intersection, when there is one, ends where an edge of one crosses the
    other, so the six edge-triangle tests decide it. Coplanar pairs count as not intersecting."""
    hit = np.zeros(len(t1), dtype=bool)
    for src, dst in ((t1, t2), (t2, t1)):
        for k in range(3):
            hit |= _segment_hits(src[:, k], src[:, (k + 1) % 3], dst[:, 0], dst[:, 1], dst[:, 2])
    return hit


def crossing_faces(vertices: np.ndarray, faces: np.ndarray, query: np.ndarray, chunk: int = 400_000) -> np.ndarray:
    """Mask over ``query`` (face indices) of the faces that intersect another face of the mesh
    with which they share no edge. Two faces sharing an edge meet along it and nowhere else
    unless coplanar; two sharing one vertex are tested too, as a triangle folded through its
    neighbour around a shared vertex is a crossing, and the shared vertex itself lies on the
    boundary of both, which the test's tolerance leaves out (in double precision: the output's
    float32 coordinates alone would put it inside). Candidates: faces whose bounding boxes
    overlap, found by centroid k-d trees (one per size class of faces, so that a few large
    triangles do not widen every search)."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    query = np.asarray(query, dtype=np.int64)
    out = np.zeros(len(query), dtype=bool)
    if len(query) == 0:
        return out
    tri = v[f]
    cen = tri.mean(axis=1)
    reach = np.linalg.norm(tri - cen[:, None], axis=2).max(axis=1)
    lo, hi = tri.min(axis=1), tri.max(axis=1)
    level = np.searchsorted(np.median(reach) * np.array([4.0, 32.0]), reach)
    for lev in np.unique(level):
        ids = np.flatnonzero(level == lev)
        tree = cKDTree(cen[ids])
        lists = tree.query_ball_point(cen[query], reach[query] + reach[ids].max() + 1e-12)
        counts = np.fromiter((len(x) for x in lists), dtype=np.int64, count=len(query))
        qi = np.repeat(np.arange(len(query)), counts)
        fj = ids[np.fromiter((j for x in lists for j in x), dtype=np.int64, count=int(counts.sum()))]
        fi = query[qi]
        overlap = (lo[fi] <= hi[fj]).all(axis=1) & (lo[fj] <= hi[fi]).all(axis=1)
        shared = (f[fi][:, :, None] == f[fj][:, None, :]).any(axis=2).sum(axis=1)
        keep = overlap & (shared < 2)
        qi, fi, fj = qi[keep], fi[keep], fj[keep]
        for s in range(0, len(qi), chunk):
            hit = triangles_intersect(tri[fi[s:s + chunk]], tri[fj[s:s + chunk]])
            out[qi[s:s + chunk][hit]] = True
    return out


def integrity(in_vertices, in_faces, out_vertices, out_faces) -> dict:
    """Did the input come through unchanged and in order? lost / moved vertex rows (moved:
    any bit of the float32 value differs) and faces changed among the first F output faces."""
    iv = np.ascontiguousarray(in_vertices, dtype=np.float32)
    ov = np.ascontiguousarray(np.asarray(out_vertices)[: len(iv)], dtype=np.float32)
    moved = int(np.count_nonzero((iv[: len(ov)].view(np.uint32) != ov.view(np.uint32)).any(axis=1)))
    fi = np.asarray(in_faces, np.int64)
    fo = np.asarray(out_faces, np.int64)[: len(fi)]
    changed = int(len(fi) - len(fo) + np.count_nonzero((fi[: len(fo)] != fo).any(axis=1)))
    return {"lost_vertices": int(len(iv) - len(ov)), "moved_vertices": moved, "changed_faces": changed,
            "input_kept": len(iv) == len(ov) and moved == 0 and changed == 0}


def mesh_scores(in_vertices, in_faces, out_vertices, new_faces, face_hole, cut_edge_keys, cut_edge_hole,
                holes: int) -> dict:
    """Every mesh score of one fill. ``new_faces`` (K, 3) rows of ``out_vertices`` (the input's
    rows first); ``face_hole`` (K,) the cut hole each new face fills, -1 for faces over other
    loops (the model's own openings); ``cut_edge_keys`` (sorted) and ``cut_edge_hole`` the edges
    the cut opened, as keys over the input's rows, and their hole (see :class:`meshcut.MeshCut`).
    An open edge is in a cut hole when it is a cut edge or an edge of a face filling a cut hole."""
    n_in, n = len(in_vertices), len(out_vertices)
    in_faces = np.asarray(in_faces, np.int64)
    new_faces = np.asarray(new_faces, np.int64).reshape(-1, 3)
    face_hole = np.asarray(face_hole, np.int64).reshape(-1)
    faces = np.concatenate([in_faces, new_faces])
    cut_keys = np.asarray(cut_edge_keys, np.int64)
    cut_hole = np.asarray(cut_edge_hole, np.int64)
    cut_keys = (cut_keys // n_in) * np.int64(n) + cut_keys % n_in  # the same edges over the output's rows
    open_keys = open_edges(faces, n)
    per_hole_open = np.zeros(holes, dtype=np.int64)
    pos = np.minimum(np.searchsorted(cut_keys, open_keys), max(len(cut_keys) - 1, 0))
    open_cut = (cut_keys[pos] == open_keys) if len(cut_keys) else np.zeros(len(open_keys), bool)
    hs = cut_hole[pos[open_cut]]
    np.add.at(per_hole_open, hs[hs >= 0], 1)
    patch_keys = edge_keys(new_faces, n)
    patch_hole = np.tile(face_hole, 3)
    order = np.argsort(patch_keys, kind="stable")
    patch_keys, patch_hole = patch_keys[order], patch_hole[order]
    pos = np.minimum(np.searchsorted(patch_keys, open_keys), max(len(patch_keys) - 1, 0))
    open_patch = ~open_cut & ((patch_keys[pos] == open_keys) if len(patch_keys) else False)
    open_patch &= patch_hole[pos] >= 0 if len(patch_keys) else False
    np.add.at(per_hole_open, patch_hole[pos[open_patch]], 1)
    faces_per_hole = np.bincount(face_hole[face_hole >= 0], minlength=holes)[:holes]
    closed = [bool(faces_per_hole[h] > 0 and per_hole_open[h] == 0) for h in range(holes)]
    patch = np.flatnonzero(face_hole >= 0) + len(in_faces)
    crossing = crossing_faces(out_vertices, faces, patch)
    angles = triangle_angles(out_vertices, new_faces[face_hole >= 0])
    smallest = angles.min(axis=1) if len(angles) else np.zeros(0)
    return {
        "open_edges_in_cut_holes": int(open_cut.sum() + open_patch.sum()),
        "open_edges_per_hole": per_hole_open.tolist(),
        "open_cut_edges_unattributed": int(np.count_nonzero(hs < 0)),
        "holes_closed": int(sum(closed)),
        "closed_per_hole": closed,
        "open_edges_total": int(len(open_keys)),
        "non_manifold_edges": non_manifold_edges(faces, n),
        "inconsistent_edges": inconsistent_edges(faces, n),
        # the input's own (a model can come with them: the fill is judged on what it adds)
        "non_manifold_edges_input": non_manifold_edges(in_faces, n_in),
        "inconsistent_edges_input": inconsistent_edges(in_faces, n_in),
        "crossing_faces": int(crossing.sum()),
        "patch_faces": int(len(patch)),
        "patch_faces_per_hole": faces_per_hole.tolist(),
        "other_new_faces": int(np.count_nonzero(face_hole < 0)),
        # per triangle its smallest angle; min and median over the cut holes' patch triangles
        "min_angle": float(smallest.min()) if len(smallest) else float("nan"),
        "median_angle": float(np.median(smallest)) if len(smallest) else float("nan"),
        "triangles_below_10": int(np.count_nonzero(smallest < 10.0)),
        **integrity(in_vertices, in_faces, out_vertices, faces),
    }
