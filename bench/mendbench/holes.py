"""Geodesic hole cutting: every vertex closer than r (along mesh edges) to a seed is removed.

The distance is Dijkstra's shortest path over the mesh edges, which slightly overestimates the
true geodesic distance (by a few percent on a regular triangulation, as a path zig-zags along
edges), so a hole is a slightly smaller disc than radius r."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from .mesh import Mesh, boundary_vertices


def edge_graph(vertices: np.ndarray, faces: np.ndarray):
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    e = np.unique(np.sort(e, axis=1), axis=0)
    w = np.linalg.norm(vertices[e[:, 0]] - vertices[e[:, 1]], axis=1)
    n = len(vertices)
    g = coo_matrix((np.concatenate([w, w]), (np.concatenate([e[:, 0], e[:, 1]]),
                                             np.concatenate([e[:, 1], e[:, 0]]))), shape=(n, n))
    return g.tocsr()


def geodesic(graph, sources, limit=np.inf) -> np.ndarray:
    """Edge-path distance from the nearest of ``sources`` to every vertex (inf beyond limit)."""
    return dijkstra(graph, directed=False, indices=np.atleast_1d(sources), limit=limit,
                    min_only=True)


@dataclass
class Cut:
    """The holed input and what was removed. ``keep`` / ``removed`` are index arrays into the
    mesh vertices; ``hole_of_removed[k]`` is the hole (0..H-1) of ``removed[k]``."""

    mesh: Mesh
    radius: float
    seeds: np.ndarray
    keep: np.ndarray
    removed: np.ndarray
    hole_of_removed: np.ndarray

    @property
    def input_positions(self) -> np.ndarray:
        return np.ascontiguousarray(self.mesh.vertices[self.keep], dtype=np.float32)

    @property
    def input_normals(self) -> np.ndarray:
        return np.ascontiguousarray(self.mesh.normals[self.keep], dtype=np.float32)

    @property
    def removed_positions(self) -> np.ndarray:
        return self.mesh.vertices[self.removed]

    @property
    def removed_normals(self) -> np.ndarray:
        return self.mesh.normals[self.removed]


#: (distance from the border, distance between centres) in hole radii, tried in turn: the
#: first lets a margin of a radius around every hole; the next ones are for models whose own
#: openings leave too little room (the beetle), down to holes that just do not touch.
PLACEMENTS = ((2.0, 3.0), (1.5, 2.5), (1.1, 2.1))


def choose_seeds(mesh: Mesh, radius: float, count: int, seed: int, graph=None) -> np.ndarray:
    """``count`` seed vertices, drawn in a fixed random order (``seed``), whose holes of radius
    ``radius`` keep away from the mesh border and from each other: centres at least 2r from the
    border and 3r apart along the surface, else the next pair of :data:`PLACEMENTS` that fits."""
    graph = edge_graph(mesh.vertices, mesh.faces) if graph is None else graph
    n = len(mesh.vertices)
    border = np.flatnonzero(boundary_vertices(mesh.faces, n))
    order = np.random.default_rng(seed).permutation(n)
    for from_border, apart in PLACEMENTS:
        allowed = np.ones(n, dtype=bool)
        if len(border):
            allowed &= geodesic(graph, border, limit=from_border * radius) >= from_border * radius
        seeds = []
        for v in order:
            if not allowed[v]:
                continue
            seeds.append(v)
            if len(seeds) == count:
                return np.asarray(seeds, dtype=np.int64)
            allowed &= geodesic(graph, v, limit=apart * radius) >= apart * radius
    raise ValueError(f"{mesh.name}: only {len(seeds)} of {count} holes of radius {radius} fit")


def cut_holes(mesh: Mesh, radius: float, seeds, graph=None) -> Cut:
    """Removes every vertex whose edge-path distance to a seed is < radius."""
    graph = edge_graph(mesh.vertices, mesh.faces) if graph is None else graph
    seeds = np.atleast_1d(np.asarray(seeds, dtype=np.int64))
    d = dijkstra(graph, directed=False, indices=seeds, limit=radius)  # (H, V)
    near = d < radius
    removed_mask = near.any(axis=0)
    removed = np.flatnonzero(removed_mask)
    hole = np.argmin(np.where(near[:, removed], d[:, removed], np.inf), axis=0)
    keep = np.flatnonzero(~removed_mask)
    return Cut(mesh, float(radius), seeds, keep, removed, hole.astype(np.int64))


def make_cut(mesh: Mesh, radius: float, count: int, seed: int) -> Cut:
    graph = edge_graph(mesh.vertices, mesh.faces)
    return cut_holes(mesh, radius, choose_seeds(mesh, radius, count, seed, graph), graph)
