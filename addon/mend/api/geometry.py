"""Neighbourhoods and local geometry on numpy arrays: spacing, kNN, normals, curvature."""

from __future__ import annotations

import numpy as np

from .. import _native
from ._validate import as_normals, as_points


def mean_spacing(positions) -> float:
    """Mean distance of a point to its nearest neighbour (the paper's |E|).

    Returns 0.0 for fewer than two points.
    """
    points = as_points(positions, allow_empty=True)
    return float(_native.mean_spacing(points))


def nearest_distances(positions) -> np.ndarray:
    """Distance of each point to its nearest other point, float32 (N,)."""
    return _native.nearest_distances(as_points(positions, allow_empty=True))


def knn(positions, k: int, queries=None) -> tuple[np.ndarray, np.ndarray]:
    """The k nearest positions of each query (default: of each position, itself excluded).

    Returns (indices (Q, k) int32, distances (Q, k) float32), nearest first. Distances are
    Euclidean (not squared).
    """
    if k < 1:
        raise ValueError(f"k must be at least 1, got {k}")
    points = as_points(positions)
    if queries is None:
        indices, distances2 = _native.knn(points, points, int(k), True)
    else:
        indices, distances2 = _native.knn(points, as_points(queries, "queries"), int(k), False)
    return indices, np.sqrt(distances2)


def compute_normals(positions, k: int = 16, orient: bool = True, orient_k: int = 10, progress=None) -> np.ndarray:
    """Unit normals by PCA of each point's k nearest neighbours, float32 (N, 3).

    With ``orient`` the normals are made consistent by minimum-spanning-tree propagation
    (Hoppe et al. 1992), the highest point of each connected part facing +z: outward on a
    closed surface.
    """
    points = as_points(positions)
    if len(points) < 3:
        raise ValueError(f"normals need at least 3 points, got {len(points)}")
    if k < 3:
        raise ValueError(f"k must be at least 3, got {k}")
    return _native.compute_normals(points, int(k), int(orient_k), bool(orient), progress)


def mean_curvature(positions, normals, k: int = 20, progress=None) -> np.ndarray:
    """Mean curvature per point, float32 (N,), from a local quadric fit over k neighbours.

    Positive where the surface bends away from the normal: a sphere with outward normals has
    +1/r everywhere.
    """
    points = as_points(positions)
    return _native.mean_curvature(points, as_normals(normals, len(points)), int(k), progress)
