"""Neighbourhoods and local geometry on numpy arrays: spacing, kNN, normals, curvature."""

from __future__ import annotations

from typing import Optional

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


def compute_normals(positions, k: Optional[int] = None, orient: bool = True, orient_k: Optional[int] = None,
                    progress=None) -> np.ndarray:
    """Unit normals by PCA of each point's k nearest neighbours, float32 (N, 3).

    With ``orient`` the normals are made consistent by minimum-spanning-tree propagation
    (Hoppe et al. 1992) over the orient_k-nearest-neighbour graph, the highest point of each
    connected part facing +z: outward on a closed surface. ``k`` and ``orient_k`` default to
    the library's (16 and 10).
    """
    points = as_points(positions)
    if len(points) < 3:
        raise ValueError(f"normals need at least 3 points, got {len(points)}")
    defaults = _native.normal_defaults()
    k = defaults["k"] if k is None else int(k)
    orient_k = defaults["orient_k"] if orient_k is None else int(orient_k)
    if k < 3 or orient_k < 1:
        raise ValueError(f"k must be at least 3 and orient_k at least 1, got {k} and {orient_k}")
    return _native.compute_normals(points, k, orient_k, bool(orient), progress)


def mean_curvature(positions, normals, k: Optional[int] = None, progress=None) -> np.ndarray:
    """Mean curvature per point, float32 (N,), from a local quadric fit over k neighbours
    (default: the library's, 16).

    Positive where the surface bends away from the normal: a sphere with outward normals has
    +1/r everywhere.
    """
    points = as_points(positions)
    k = _native.normal_defaults()["curvature_k"] if k is None else int(k)
    return _native.mean_curvature(points, as_normals(normals, len(points)), k, progress)
