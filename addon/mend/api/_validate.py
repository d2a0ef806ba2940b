"""Input checks shared by the API functions: clear messages instead of native errors."""

from __future__ import annotations

import numpy as np


def as_points(array, name: str = "positions", allow_empty: bool = False) -> np.ndarray:
    """Return ``array`` as a C-ordered float32 (N, 3) array, copying only when needed.

    Raises ValueError naming the argument when the shape is wrong or a coordinate is not finite.
    """
    points = np.asarray(array)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3), got {points.shape}")
    if not np.issubdtype(points.dtype, np.number):
        raise ValueError(f"{name} must be numeric, got dtype {points.dtype}")
    points = np.ascontiguousarray(points, dtype=np.float32)
    if not allow_empty and len(points) == 0:
        raise ValueError(f"{name} has no points (the cloud is empty)")
    if not np.isfinite(points).all():
        bad = int(np.flatnonzero(~np.isfinite(points).all(axis=1))[0])
        raise ValueError(f"{name} has a non-finite coordinate (first at row {bad})")
    return points


def as_normals(array, count: int, name: str = "normals") -> np.ndarray:
    """Return ``array`` as float32 (count, 3) C-ordered normals."""
    normals = as_points(array, name, allow_empty=count == 0)
    if len(normals) != count:
        raise ValueError(f"{name} has {len(normals)} rows, positions have {count}")
    return normals
