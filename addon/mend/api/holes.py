"""Hole detection on numpy arrays: boundary probability per point, hole loops, selection.

Method (Bendels, Schnabel, Klein 2006): each point's k neighbours, projected onto its tangent
plane, give an angle, a half-disc and a shape criterion; their weighted sum is the boundary
probability. Points above ``threshold`` are linked into bands, each band is peeled into
closed loops by gate-cut shortest cost paths. The surface's closure (the winding number of the
oriented cloud just either side of it: about 1 when it closes around its loops, 0 for an open
sheet) decides each loop's kind: on a closed surface every loop is a ``'hole'``; on an open one
the longest loop is its ``'border'`` and the others are holes.
Lengths of the options are in units of the local point spacing; the options themselves are
:data:`mend.OPTIONS`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable, Optional

import numpy as np

from .. import _native
from ._validate import as_normals, as_points
from .options import option_table

__all__ = ["HoleDetection", "Loop", "detect_holes", "select_holes"]


@dataclass(frozen=True)
class Loop:
    """One closed boundary: a hole's rim or the outer border of an open scan."""

    id: int
    kind: str  #: ``'hole'`` or ``'border'``
    points: np.ndarray  #: point indices in loop order, int32 (the closing edge is implied)
    perimeter: float
    diameter: float  #: largest distance between two loop points
    area: float  #: area of the loop's polygon (for a hole: of the missing region)
    reason: str = ""  #: why the loop got its kind
    #: fraction of the loop's inside that the cloud already covers (0 for a hole)
    fullness: float = 0.0
    mean_probability: float = 0.0
    centroid: tuple = (0.0, 0.0, 0.0)
    normal: tuple = (0.0, 0.0, 0.0)

    @property
    def is_hole(self) -> bool:
        return self.kind == "hole"


@dataclass(frozen=True)
class HoleDetection:
    """Result of :func:`detect_holes`."""

    boundary_probability: np.ndarray  #: (N,) float32 in [0, 1]
    hole_id: np.ndarray  #: (N,) int32: the loop id on loop points, -1 elsewhere
    loops: list  #: list of :class:`Loop`, largest first; ``loops[i].id == i``
    spacing: float  #: mean nearest-neighbour distance of the cloud
    #: closure of the surface: about 1 closed (every loop a hole), 0 an open sheet
    closure: float = 0.0
    normals_estimated: bool = False  #: the call computed normals (none were given)
    #: median nearest-neighbour distance over median density spacing: about 0.5 for white noise
    #: (uniformly random points), 0.75-1.1 for regular samplings
    sampling_regularity: float = 1.0
    #: when the regularity was below ``min_regularity``: the rows of the blue-noise subset
    #: detection ran on (loops name only these; the other rows take their nearest one's
    #: probability); else empty
    subset_rows: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int32), repr=False)
    positions: Optional[np.ndarray] = field(default=None, repr=False)  #: the input (for selection)
    #: the mesh's topology report when :func:`mend.detect_mesh_holes` made it (boundary edges,
    #: non-manifold edges and vertices, degenerate and duplicate triangles, ...), else None
    mesh: Optional[dict] = None
    #: the library's own result, which fill_holes(detection=...) fills without detecting again
    _native: object = field(default=None, repr=False, compare=False)

    @property
    def holes(self) -> list:
        return [loop for loop in self.loops if loop.kind == "hole"]

    @property
    def borders(self) -> list:
        return [loop for loop in self.loops if loop.kind == "border"]


def detect_holes(positions, normals=None, *, progress=None, **options) -> HoleDetection:
    """Find the holes (and the outer border of an open scan) of a point cloud.

    :param positions: (N, 3) points.
    :param normals: (N, 3) unit normals, or None to estimate oriented normals.
    :param progress: an optional :class:`mend.Progress` for progress and cancellation.
    :param options: detection options by name (see :data:`mend.OPTIONS`; those with scope
        ``"detect"``), listed below.
    :raises ValueError: bad shapes, non-finite coordinates, too few points, an unknown option
        or one out of its range.
    :raises mend.Cancelled: when ``progress.cancel()`` was called.
    """
    points = as_points(positions)
    normals_array = None if normals is None else as_normals(normals, len(points))
    raw = _native.detect_holes(points, normals_array, dict(options), progress)
    return _detection(raw, points)


def _detection(raw: dict, points: np.ndarray) -> HoleDetection:
    """A :class:`HoleDetection` of the native detection dict."""
    loops = [
        Loop(
            id=int(item["id"]),
            kind=str(item["kind"]),
            points=item["points"],
            perimeter=float(item["perimeter"]),
            diameter=float(item["diameter"]),
            area=float(item["area"]),
            reason=str(item["reason"]),
            fullness=float(item["fullness"]),
            mean_probability=float(item["mean_probability"]),
            centroid=tuple(item["centroid"]),
            normal=tuple(item["normal"]),
        )
        for item in raw["loops"]
    ]
    return HoleDetection(
        boundary_probability=raw["boundary_probability"],
        hole_id=raw["hole_id"],
        loops=loops,
        spacing=float(raw["spacing"]),
        closure=float(raw["closure"]),
        normals_estimated=bool(raw["normals_estimated"]),
        sampling_regularity=float(raw["sampling_regularity"]),
        subset_rows=raw["subset_rows"],
        positions=points,
        mesh=dict(raw["mesh"]) if "mesh" in raw else None,
        _native=raw["result"],
    )


detect_holes.__doc__ += "\n" + option_table("detect") + "\n"


def select_holes(
    detection: HoleDetection,
    min_diameter: Optional[float] = None,
    max_diameter: Optional[float] = None,
    kinds: Iterable[str] = ("hole",),
    touching=None,
    *,
    touch_radius: Optional[float] = None,
    min_points: Optional[int] = None,
    max_points: Optional[int] = None,
    in_spacings: bool = False,
    positions=None,
) -> list:
    """The loops of ``detection`` to fill, in id order.

    :param min_diameter, max_diameter: bounds on the loop diameter (scene units); None: no bound.
    :param kinds: which kinds to keep (``'hole'``, ``'border'``).
    :param touching: point indices (a user's selection): keep only loops passing within
        ``touch_radius`` (default two spacings) of one of them.
    :param min_points, max_points: bounds on the number of loop points.
    :param in_spacings: diameters and ``touch_radius`` are in units of ``detection.spacing``.
    :param positions: the cloud's positions (default: those detection was computed on).
    """
    scale = detection.spacing if in_spacings else 1.0
    if min_diameter is not None:
        min_diameter = float(min_diameter) * scale
    if max_diameter is not None:
        max_diameter = float(max_diameter) * scale
    kinds = {kinds} if isinstance(kinds, str) else set(kinds)
    unknown = kinds - {"hole", "border"}
    if unknown:
        raise ValueError(f"unknown loop kinds {sorted(unknown)}; use 'hole' and/or 'border'")
    chosen = [
        loop
        for loop in detection.loops
        if loop.kind in kinds
        and (min_diameter is None or loop.diameter >= min_diameter)
        and (max_diameter is None or loop.diameter <= max_diameter)
        and (min_points is None or len(loop.points) >= min_points)
        and (max_points is None or len(loop.points) <= max_points)
    ]
    if touching is None:
        return chosen
    points = detection.positions if positions is None else as_points(positions)
    if points is None:
        raise ValueError("select_holes(touching=...) needs the positions")
    picked = np.asarray(touching, dtype=np.int64).reshape(-1)
    if picked.size == 0:
        return []
    if picked.min() < 0 or picked.max() >= len(points):
        raise ValueError(f"touching has a point index outside [0, {len(points)})")
    radius = 2.0 * detection.spacing if touch_radius is None else float(touch_radius) * scale
    touched = np.ascontiguousarray(points[picked], dtype=np.float32)
    result = []
    for loop in chosen:
        rim = np.ascontiguousarray(points[loop.points], dtype=np.float32)
        _, distances2 = _native.knn(touched, rim, 1, False)
        if np.sqrt(distances2.min()) <= radius:
            result.append(loop)
    return result
