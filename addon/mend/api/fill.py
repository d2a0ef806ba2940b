"""Hole filling on numpy arrays: smooth patches over the detected holes (paper, section 4),
then detail synthesized from the scan (section 5).

Per hole: the influence region around the rim (PCA plane, offset convex hull), a multi-level
compactly supported RBF fitted to it (Ohtake et al. 2003), and its zero set resampled on a
sparse OpenVDB grid and thinned to the scan's density. With ``detail=True`` (the default) the
new points then move along their normals by relief copied from the scan around the hole
(detail texture with the trilateral or Laplacian operator, patching units, texture grids,
constrained texture optimization); input points never move.
"""

from __future__ import annotations

import types
from dataclasses import dataclass, field
from typing import Iterable, Optional

import numpy as np

from .. import _native
from ._validate import as_normals, as_points

__all__ = ["FILL_HOLES_DEFAULTS", "FILL_HOLES_OPTIONS", "FillResult", "fill_holes"]

#: The names fill_holes(**stage_options) accepts, as the library publishes them.
FILL_HOLES_OPTIONS = frozenset(_native.fill_stage_options())
#: The library's default of each stage option (what fill_holes uses when it is not given).
FILL_HOLES_DEFAULTS = types.MappingProxyType(dict(_native.fill_stage_defaults()))

_COORDINATE_COLUMNS = {"x": ("positions", 0), "y": ("positions", 1), "z": ("positions", 2),
                       "nx": ("normals", 0), "ny": ("normals", 1), "nz": ("normals", 2)}


@dataclass
class FillResult:
    """Result of :func:`fill_holes`: the N input rows first (unchanged), then the M new ones."""

    positions: np.ndarray  #: (N+M, 3) float32
    normals: np.ndarray  #: (N+M, 3) float32 (estimated on the input rows when none were given)
    filled: np.ndarray  #: (N+M,) uint8: 1 on new points
    hole_id: np.ndarray  #: (N+M,) int32: hole id on new points and rim points, -1 elsewhere
    #: (N+M,) float32 detail texture (eq. 2, bumps positive): synthesized on new points; the
    #: scan's own on input points around filled holes (where the detail stage evaluated it), 0
    #: elsewhere and everywhere with detail off.
    detail: np.ndarray
    attributes: dict  #: the input columns extended to N+M rows, plus ``filled`` and ``hole_id``
    holes: list  #: per filled hole: dict with id, kind, added, region_points, offset, ...
    timings: dict  #: stage name -> seconds (detail stages included)
    spacing: float = 0.0  #: mean nearest-neighbour distance of the input
    input_count: int = 0  #: N
    #: regularity of the sampling (about 0.5 for white noise, 0.75-1.1 for regular samplings)
    sampling_regularity: float = 1.0
    #: rows hole detection ran on: fewer than N when the sampling was irregular (a blue-noise subset)
    detection_rows: int = 0
    _ply: object = field(default=None, repr=False)

    @property
    def added(self) -> int:
        """Number of new points (M)."""
        return len(self.positions) - self.input_count

    def to_point_cloud(self):
        """The result as a :class:`mend.PointCloud` (keeping the input's PLY layout, if any)."""
        from .io import PointCloud

        return PointCloud(positions=self.positions, normals=self.normals, attributes=dict(self.attributes),
                          _ply=self._ply)


def _extend_column(name: str, values, input_count: int, nearest: np.ndarray, result: dict) -> np.ndarray:
    """A column extended to the new rows: floats as the mean of the nearest input points,
    anything else (labels, colours) copied from the nearest one; coordinate columns (a PLY's
    double x, y, z, nx, ny, nz) from the new positions and normals."""
    column = np.asarray(values)
    if len(column) != input_count:
        raise ValueError(f"attribute {name!r} has {len(column)} rows, positions have {input_count}")
    if column.dtype == bool:
        column = column.astype(np.uint8)
    if name in _COORDINATE_COLUMNS and column.ndim == 1:
        source, axis = _COORDINATE_COLUMNS[name]
        new = result[source][input_count:, axis].astype(column.dtype)
    elif len(nearest) == 0:
        new = column[:0]
    elif np.issubdtype(column.dtype, np.floating):
        new = column[nearest].mean(axis=1).astype(column.dtype)
    else:
        new = column[nearest[:, 0]]
    return np.concatenate([column, new], axis=0)


def fill_holes(
    positions,
    normals=None,
    attributes: Optional[dict] = None,
    *,
    detail: bool = True,
    operator: str = "trilateral",
    holes: Optional[Iterable[int]] = None,
    min_diameter: Optional[float] = None,
    max_diameter: Optional[float] = None,
    include_borders: bool = False,
    seed: int = 0,
    attribute_k: int = 4,
    progress=None,
    **stage_options,
) -> FillResult:
    """Fill the holes of a point cloud with smooth patches and synthesized detail.

    :param positions: (N, 3) points, or a :class:`mend.PointCloud` (then ``normals`` and
        ``attributes`` default to the cloud's).
    :param normals: (N, 3) oriented normals; estimated (PCA + MST orientation) when None.
    :param attributes: name -> (N,) or (N, c) columns, extended to the new rows (floats: mean of
        the 4 nearest input points; other types: copied from the nearest).
    :param detail: synthesize detail on the patches (default True); False: smooth patches only.
    :param operator: detail texture operator, ``"trilateral"`` (default) or ``"laplacian"``.
    :param holes: loop ids to fill (as :func:`mend.detect_holes` numbers them); default all holes.
    :param min_diameter, max_diameter: fill only holes within these diameters (scene units).
    :param include_borders: also fill the outer border of an open scan.
    :param seed: seed of the random choices (the result is deterministic for a seed).
    :param attribute_k: float attributes of a new point are the mean over this many nearest
        input points (others are copied from the nearest).
    :param progress: a :class:`mend.Progress` for progress and cancellation.
    :param stage_options: advanced parameters by name, the set :data:`FILL_HOLES_OPTIONS`
        (the library publishes it): influence region (alpha, beta, base_offset, ... in
        spacings), RBF (finest_support, fit_support, tangent_terms, region_quadric, ...),
        resampling (voxel_size, min_input_distance, disk_packing, ...), detection (threshold,
        k, min_points, min_perimeter, link_radius) and detail (detail_normals,
        detail_iterations, constraint_weight, ...). Their meaning and defaults are documented
        on the C++ Options structs (native/include/mend/*.h).
    :returns: a :class:`FillResult`; its first N rows are the input's, bit for bit. Per-hole
        detail figures (iterations, energy, seconds) are in ``holes``, stage times in ``timings``.
    :raises ValueError: bad input, an unknown hole id, operator or stage option.
    """
    ply = None
    if hasattr(positions, "positions") and not isinstance(positions, np.ndarray):
        cloud = positions
        positions = cloud.positions
        normals = cloud.normals if normals is None else normals
        attributes = dict(cloud.attributes) if attributes is None else attributes
        ply = getattr(cloud, "_ply", None)
    if operator not in ("trilateral", "laplacian"):
        raise ValueError(f"operator must be 'trilateral' or 'laplacian', got {operator!r}")
    points = as_points(positions)
    normal_array = None if normals is None else as_normals(normals, len(points))
    ids = [] if holes is None else [int(i) for i in holes]
    if any(i < 0 for i in ids):
        raise ValueError(f"hole ids must be non-negative, got {ids}")
    lower = 0.0 if min_diameter is None else float(min_diameter)
    upper = float("inf") if max_diameter is None else float(max_diameter)
    if lower > upper:
        raise ValueError(f"min_diameter {lower} exceeds max_diameter {upper}")
    if int(seed) < 0:
        raise ValueError(f"seed must be non-negative, got {seed}")
    if int(attribute_k) < 1:
        raise ValueError(f"attribute_k must be at least 1, got {attribute_k}")

    native = _native.fill_holes(points, normal_array, bool(detail), operator, ids, lower, upper, bool(include_borders), int(seed), int(attribute_k),
                                dict(stage_options), progress)
    n = len(points)
    columns = {}
    for name, values in (attributes or {}).items():
        if name in ("filled", "hole_id", "detail"):
            continue  # replaced below
        columns[str(name)] = _extend_column(str(name), values, n, native["nearest"], native)
    columns["filled"] = native["filled"]
    columns["hole_id"] = native["hole_id"]
    columns["detail"] = native["detail"]
    return FillResult(
        positions=native["positions"],
        normals=native["normals"],
        filled=native["filled"],
        hole_id=native["hole_id"],
        detail=native["detail"],
        attributes=columns,
        holes=list(native["holes"]),
        timings=dict(native["timings"]),
        spacing=float(native["spacing"]),
        input_count=n,
        sampling_regularity=float(native["sampling_regularity"]),
        detection_rows=int(native["detection_rows"]),
        _ply=ply,
    )
