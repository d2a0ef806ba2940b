"""Holes cut as faces: the geodesic disks of :mod:`holes` (same models, radii and seeds), with
every triangle that touches a removed vertex removed too and the removed vertices dropped, so
that the input is a mesh with real holes (loops of boundary edges).

Which boundary edges are the cut's: an edge of the holed mesh is a *cut edge* when it bounds
one face here and bounded two in the complete mesh; the model's own openings keep their edges
(one face in both). Loops are traced on the boundary edges as the faces direct them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .holes import Cut, choose_seeds, cut_holes, edge_graph
from .mesh import Mesh


def edge_keys(faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """Undirected edge key lo * n + hi of each face corner's edge, (3F,) in the order
    (0,1), (1,2), (2,0) of every face."""
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    e.sort(axis=1)
    return e[:, 0] * np.int64(n_vertices) + e[:, 1]


def directed_edges(faces: np.ndarray) -> np.ndarray:
    """(3F, 2) directed edges a->b of every face, in the order of :func:`edge_keys`."""
    return np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])


def boundary_edges(faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """(B, 2) directed edges used by exactly one triangle, as that triangle runs them."""
    keys = edge_keys(faces, n_vertices)
    _, inverse, counts = np.unique(keys, return_inverse=True, return_counts=True)
    return directed_edges(faces)[counts[inverse.ravel()] == 1]


def trace_loops(edges: np.ndarray) -> list[np.ndarray]:
    """Simple closed loops of directed edges (each edge a->b used once). A vertex with two
    outgoing edges (two loops touching there) is split apart: a walk that comes back to a vertex
    it already passed closes the loop between the two visits. Open chains are dropped."""
    out: dict[int, list[int]] = {}
    for a, b in edges.tolist():
        out.setdefault(a, []).append(b)
    loops = []
    while out:
        start = next(iter(out))
        walk, where = [start], {start: 0}
        v = start
        while True:
            nxt = out.get(v)
            if not nxt:
                break  # an open chain: nothing closes it
            w = nxt.pop()
            if not nxt:
                del out[v]
            if w in where:
                i = where[w]
                loops.append(np.asarray(walk[i:], dtype=np.int64))
                for u in walk[i + 1:]:
                    del where[u]
                walk = walk[: i + 1]
                v = w
                if w == start and w not in out:
                    break
                continue
            where[w] = len(walk)
            walk.append(w)
            v = w
    return [lp for lp in loops if len(lp) >= 3]


@dataclass
class MeshCut:
    """A cut as faces. ``cut`` is the cloud benchmark's :class:`holes.Cut` with ``keep`` and
    ``removed`` updated (vertices that lost every face move to ``removed``, to the hole of their
    nearest removed vertex); ``faces`` index ``cut.keep`` (the input's vertex rows);
    ``hole_loops[h]`` the loops (input rows, in the faces' direction) of cut hole h;
    ``own_loops`` the loops of the model's own openings; ``cut_edge_keys`` the sorted undirected
    keys (lo * N + hi over input rows) of every cut edge and ``cut_edge_hole`` its hole (that of
    its loop, or of the removed vertices next to it where it is on no closed loop); ``orphans``:
    vertices dropped for lack of faces."""

    cut: Cut
    faces: np.ndarray
    hole_loops: list
    own_loops: list
    cut_edge_keys: np.ndarray
    cut_edge_hole: np.ndarray
    orphans: int

    def hole_vertices(self, holes: int) -> list[set]:
        """Per cut hole, the input rows on its cut edges: its rim, also where the rim does not
        close into a loop of edges (it runs along a seam of the mesh's non-manifold edges)."""
        n = len(self.cut.input_positions)
        out = [set() for _ in range(holes)]
        for key, hole in zip(self.cut_edge_keys.tolist(), self.cut_edge_hole.tolist()):
            if hole >= 0:
                out[hole].update((key // n, key % n))
        return out

    @property
    def positions(self) -> np.ndarray:
        return self.cut.input_positions

    @property
    def normals(self) -> np.ndarray:
        return self.cut.input_normals


def cut_as_faces(cut: Cut) -> MeshCut:
    """The holed mesh of a vertex cut (see the module doc)."""
    m = cut.mesh
    n = len(m.vertices)
    removed = np.zeros(n, dtype=bool)
    removed[cut.removed] = True
    faces = m.faces[~removed[m.faces].any(axis=1)]
    used = np.zeros(n, dtype=bool)
    used[faces.ravel()] = True
    orphan = ~removed & ~used
    removed_ids, hole_of = cut.removed, cut.hole_of_removed
    if orphan.any():
        ids = np.flatnonzero(orphan)
        _, near = cKDTree(m.vertices[cut.removed]).query(m.vertices[ids])
        removed_ids = np.concatenate([removed_ids, ids])
        hole_of = np.concatenate([hole_of, cut.hole_of_removed[near]])
        order = np.argsort(removed_ids)
        removed_ids, hole_of = removed_ids[order], hole_of[order]
    keep = np.flatnonzero(used)
    new_cut = Cut(m, cut.radius, cut.seeds, keep, removed_ids, hole_of)
    row = np.full(n, -1, dtype=np.int64)
    row[keep] = np.arange(len(keep))
    f = row[faces]

    full_keys, full_counts = np.unique(edge_keys(m.faces, n), return_counts=True)
    b = boundary_edges(f, len(keep))
    orig = keep[b]
    okey = np.minimum(orig[:, 0], orig[:, 1]) * np.int64(n) + np.maximum(orig[:, 0], orig[:, 1])
    was = full_counts[np.searchsorted(full_keys, okey)]
    is_cut = was >= 2
    cut_keys = np.sort(np.minimum(b[is_cut, 0], b[is_cut, 1]) * np.int64(len(keep))
                       + np.maximum(b[is_cut, 0], b[is_cut, 1]))

    # the hole of each cut loop: that of the removed vertices next to its vertices
    graph = edge_graph(m.vertices, m.faces)
    hole_of_vertex = np.full(n, -1, dtype=np.int64)
    hole_of_vertex[removed_ids] = hole_of
    hole_loops = [[] for _ in range(len(cut.seeds))]
    cut_hole = np.full(len(cut_keys), -1, dtype=np.int64)
    own = []
    edge_is_cut = dict(zip(map(tuple, b.tolist()), is_cut.tolist()))
    for lp in trace_loops(b):
        loop_edges = zip(lp.tolist(), np.roll(lp, -1).tolist())
        if not any(edge_is_cut.get(e, False) for e in loop_edges):
            own.append(lp)
            continue
        nb = graph[keep[lp]].indices
        hs = hole_of_vertex[nb]
        hs = hs[hs >= 0]
        h = int(np.bincount(hs).argmax()) if len(hs) else 0
        hole_loops[h].append(lp)
        a, b2 = lp, np.roll(lp, -1)
        keys = np.minimum(a, b2) * np.int64(len(keep)) + np.maximum(a, b2)
        at = np.searchsorted(cut_keys, keys)
        hit = at < len(cut_keys)
        hit[hit] = cut_keys[at[hit]] == keys[hit]
        cut_hole[at[hit]] = h
    # cut edges on no closed loop (a rim that runs along a seam of non-manifold edges, where
    # the boundary edges make an open chain): the hole of the removed vertices next to them
    for i in np.flatnonzero(cut_hole < 0):
        ends = keep[[cut_keys[i] // len(keep), cut_keys[i] % len(keep)]]
        hs = hole_of_vertex[graph[ends].indices]
        hs = hs[hs >= 0]
        if len(hs):
            cut_hole[i] = int(np.bincount(hs).argmax())
    return MeshCut(new_cut, f, hole_loops, own, cut_keys, cut_hole, int(orphan.sum()))


def make_mesh_cut(m: Mesh, radius: float, count: int, seed: int, graph=None) -> MeshCut:
    """The cloud benchmark's cut of (radius, count, seed) on ``m``, as faces."""
    graph = edge_graph(m.vertices, m.faces) if graph is None else graph
    return cut_as_faces(cut_holes(m, radius, choose_seeds(m, radius, count, seed, graph), graph))
