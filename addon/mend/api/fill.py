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

from dataclasses import dataclass, field
from typing import Iterable, Optional

import numpy as np

from .. import _native
from ._validate import as_normals, as_points
from .options import option_table

__all__ = ["FillResult", "fill_holes"]

#: Columns fill_holes writes itself: an input column of one of these names is replaced.
OUTPUT_COLUMNS = ("filled", "hole_id", "detail")
#: Largest loop id (the library numbers loops with int32).
_MAX_HOLE_ID = 2**31 - 1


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
    #: the input columns extended to N+M rows (by the library's rule: floats the mean of the
    #: attribute_k nearest input points, others the nearest one's), then filled, hole_id, detail
    attributes: dict
    holes: list  #: per filled hole: dict with id, kind, added, region_points, offset, ...
    timings: dict  #: stage name -> seconds (detail stages included)
    spacing: float = 0.0  #: mean nearest-neighbour distance of the input
    input_count: int = 0  #: N
    #: regularity of the sampling (about 0.5 for white noise, 0.75-1.1 for regular samplings)
    sampling_regularity: float = 1.0
    #: rows hole detection ran on: fewer than N when the sampling was irregular (a blue-noise subset)
    detection_rows: int = 0
    #: closure of the surface (about 1 closed: every loop a hole; 0 an open sheet)
    closure: float = 0.0
    #: the detected loops that were not filled: dicts with id, kind, points, diameter and reason
    #: (why, and the option that would fill it)
    left_open: list = field(default_factory=list)
    #: what the caller should know about the input, one sentence each (for example normals
    #: inconsistently oriented, re-oriented for the computation)
    warnings: list = field(default_factory=list)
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


def _columns(attributes: Optional[dict], count: int) -> list:
    """The attribute columns as the library takes them: [(name, C-ordered array)], bool as
    uint8, without the columns fill_holes writes itself."""
    columns = []
    for name, values in (attributes or {}).items():
        if str(name) in OUTPUT_COLUMNS:
            continue
        column = np.asarray(values)
        if column.dtype == bool:
            column = column.astype(np.uint8)
        if column.ndim not in (1, 2) or len(column) != count:
            raise ValueError(f"attribute {name!r} has shape {column.shape}, positions have {count} rows")
        columns.append((str(name), np.ascontiguousarray(column)))
    return columns


def fill_holes(positions, normals=None, attributes: Optional[dict] = None, *, holes: Optional[Iterable[int]] = None,
               min_diameter: Optional[float] = None, max_diameter: Optional[float] = None, detection=None,
               progress=None, **options) -> FillResult:
    """Fill the holes of a point cloud with smooth patches and synthesized detail.

    :param positions: (N, 3) points, or a :class:`mend.PointCloud` (then ``normals`` and
        ``attributes`` default to the cloud's).
    :param normals: (N, 3) oriented normals; estimated (PCA + MST orientation) when None.
    :param attributes: name -> (N,) or (N, c) columns of a PLY type (int8, uint8, int16, uint16,
        int32, uint32, float32, float64; bool is taken as uint8), extended to the new rows.
    :param holes: loop ids to fill (as :func:`mend.detect_holes` numbers them); default all holes.
    :param min_diameter, max_diameter: fill only holes within these diameters (scene units).
    :param detection: the :class:`mend.HoleDetection` of these positions: its loops are filled
        without detecting again (the detection options are then not used).
    :param progress: a :class:`mend.Progress` for progress and cancellation.
    :param options: any option of :data:`mend.OPTIONS` by name, listed below.
    :returns: a :class:`FillResult`; its first N rows are the input's, bit for bit. Per-hole
        detail figures (iterations, energy, seconds) are in ``holes``, stage times in ``timings``.
    :raises ValueError: bad input, an unknown hole id, an unknown option or one out of range.
    """
    ply = None
    if hasattr(positions, "positions") and not isinstance(positions, np.ndarray):
        cloud = positions
        positions = cloud.positions
        normals = cloud.normals if normals is None else normals
        attributes = dict(cloud.attributes) if attributes is None else attributes
        ply = getattr(cloud, "_ply", None)
    points = as_points(positions)
    normal_array = None if normals is None else as_normals(normals, len(points))
    ids, lower, upper = _selection(holes, min_diameter, max_diameter)
    columns = _columns(attributes, len(points))
    if detection is None:
        native = _native.fill_holes(points, normal_array, columns, ids, lower, upper, dict(options), progress)
    else:
        if getattr(detection, "_native", None) is None:
            raise ValueError("detection must be the HoleDetection that mend.detect_holes returned")
        native = _native.fill_detected_holes(points, normal_array, columns, detection._native, ids, lower, upper,
                                             dict(options), progress)
    return FillResult(**_result_fields(native, len(points)), _ply=ply)


def _selection(holes, min_diameter, max_diameter) -> tuple:
    """The hole choice as the library takes it: (ids, lower, upper), checked."""
    ids = [] if holes is None else [int(i) for i in holes]
    if any(not 0 <= i <= _MAX_HOLE_ID for i in ids):
        raise ValueError(f"hole ids are loop numbers from 0 to {_MAX_HOLE_ID}, got {ids}")
    lower = 0.0 if min_diameter is None else float(min_diameter)
    upper = float("inf") if max_diameter is None else float(max_diameter)
    if not 0.0 <= lower <= upper:
        raise ValueError(f"min_diameter and max_diameter must satisfy 0 <= min <= max, got {lower} and {upper}")
    return ids, lower, upper


def _result_fields(native: dict, input_count: int) -> dict:
    """The FillResult fields of a native fill's dict (the fill bindings' common part)."""
    extended = dict(native["attributes"])
    return dict(
        positions=native["positions"],
        normals=native["normals"],
        filled=extended["filled"],
        hole_id=extended["hole_id"],
        detail=extended["detail"],
        attributes=extended,
        holes=list(native["holes"]),
        timings=dict(native["timings"]),
        spacing=float(native["spacing"]),
        input_count=input_count,
        sampling_regularity=float(native["sampling_regularity"]),
        detection_rows=int(native["detection_rows"]),
        closure=float(native["closure"]),
        left_open=list(native["left_open"]),
        warnings=list(native["warnings"]),
    )


fill_holes.__doc__ += "\n" + option_table("fill") + "\n"
