"""Hole detection on numpy arrays: boundary probability per point, hole loops, selection.

Method (Bendels, Schnabel, Klein 2006): each point's k neighbours, projected onto its tangent
plane, give an angle, a half-disc and a shape criterion; their weighted sum is the boundary
probability. Points above ``threshold`` are linked into bands, each band is peeled into
closed loops by gate-cut shortest cost paths, and each loop is classified as a ``'hole'`` or
as the ``'border'`` of an open scan (which side of the loop the missing surface is on).
Lengths of the options are in units of the local point spacing.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable, Optional

import numpy as np

from .. import _native
from ._validate import as_normals, as_points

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
    side_score: float = 0.0  #: > 0 missing surface inside the loop (hole), < 0 outside (border)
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
    normals_estimated: bool = False  #: the call computed normals (none were given)
    #: median nearest-neighbour distance over median density spacing: about 0.5 for white noise
    #: (uniformly random points), 0.75-1.1 for regular samplings
    sampling_regularity: float = 1.0
    #: when the regularity was below ``min_regularity``: the rows of the blue-noise subset
    #: detection ran on (loops name only these; the other rows take their nearest one's
    #: probability); else empty
    subset_rows: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int32), repr=False)
    positions: Optional[np.ndarray] = field(default=None, repr=False)  #: the input (for selection)

    @property
    def holes(self) -> list:
        return [loop for loop in self.loops if loop.kind == "hole"]

    @property
    def borders(self) -> list:
        return [loop for loop in self.loops if loop.kind == "border"]


def detect_holes(
    positions,
    normals=None,
    *,
    threshold: float = 0.45,
    k: int = 16,
    min_points: int = 10,
    min_perimeter: float = 8.0,
    link_radius: float = 3.5,
    angle_weight: float = 0.5,
    half_disc_weight: float = 0.3,
    shape_weight: float = 0.2,
    gate_radius: float = 6.0,
    peel_radius: float = 2.0,
    undecided_score: float = 0.2,
    normal_k: int = 16,
    min_regularity: float = 0.7,
    exclusion_radius: float = 1.0,
    reverse_from: float = 0.45,
    progress=None,
) -> HoleDetection:
    """Find the holes (and the outer border of an open scan) of a point cloud.

    :param positions: (N, 3) points.
    :param normals: (N, 3) unit normals, or None to estimate oriented normals.
    :param threshold: boundary probability from which a point is a boundary candidate.
    :param k: neighbours per point for the criteria (N must exceed k).
    :param min_points: loops with fewer points are noise and dropped.
    :param min_perimeter: loops shorter than this many spacings are dropped.
    :param link_radius: candidates closer than this many spacings are linked.
    :param angle_weight, half_disc_weight, shape_weight: criterion weights (normalised to sum 1).
    :param gate_radius: radius (spacings, along the band) of the gate that makes a loop go around.
    :param peel_radius: candidates within this many spacings of a found loop leave the band.
    :param undecided_score: loops whose hole/border side score is below this are classified by size.
    :param min_regularity: below this sampling regularity (white-noise-like points) detection runs
        on a blue-noise subset of the rows; 0 turns that off.
    :param exclusion_radius: the subset's exclusion radius, in local density spacings.
    :param reverse_from: points with a boundary probability of at least this are measured again
        with their reverse neighbours (the points that have them among their k nearest), which
        clears a density step's false border; above 1 turns that off.
    :param normal_k: neighbours per normal when the normals are estimated.
    :param progress: an optional :class:`mend.Progress` for progress and cancellation.
    :raises ValueError: bad shapes, non-finite coordinates, too few points, bad options.
    :raises mend.Cancelled: when ``progress.cancel()`` was called.
    """
    points = as_points(positions)
    if k < 3:
        raise ValueError(f"k must be at least 3, got {k}")
    if len(points) < k + 1:
        raise ValueError(f"hole detection needs at least {k + 1} points (k + 1), got {len(points)}")
    if not 0.0 <= threshold <= 1.0:
        raise ValueError(f"threshold must be in [0, 1], got {threshold}")
    if link_radius <= 0:
        raise ValueError(f"link_radius must be positive, got {link_radius}")
    if gate_radius <= 0 or peel_radius < 0:
        raise ValueError(f"gate_radius must be positive and peel_radius non-negative, got {gate_radius}, {peel_radius}")
    if not 0.0 <= undecided_score <= 1.0:
        raise ValueError(f"undecided_score must be in [0, 1], got {undecided_score}")
    if normal_k < 3:
        raise ValueError(f"normal_k must be at least 3, got {normal_k}")
    if not reverse_from >= 0:
        raise ValueError(f"reverse_from must be non-negative, got {reverse_from}")
    if not min_regularity >= 0 or not exclusion_radius > 0:
        raise ValueError(f"min_regularity must be >= 0 and exclusion_radius > 0, got {min_regularity}, {exclusion_radius}")
    if min(angle_weight, half_disc_weight, shape_weight) < 0 or angle_weight + half_disc_weight + shape_weight <= 0:
        raise ValueError("criterion weights must be non-negative and not all zero")
    normals_array = None if normals is None else as_normals(normals, len(points))
    raw = _native.detect_holes(
        points,
        normals_array,
        float(threshold),
        int(k),
        int(min_points),
        float(min_perimeter),
        float(link_radius),
        float(angle_weight),
        float(half_disc_weight),
        float(shape_weight),
        float(gate_radius),
        float(peel_radius),
        float(undecided_score),
        int(normal_k),
        float(min_regularity),
        float(exclusion_radius),
        float(reverse_from),
        progress,
    )
    loops = [
        Loop(
            id=int(item["id"]),
            kind=str(item["kind"]),
            points=item["points"],
            perimeter=float(item["perimeter"]),
            diameter=float(item["diameter"]),
            area=float(item["area"]),
            side_score=float(item["side_score"]),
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
        normals_estimated=bool(raw["normals_estimated"]),
        sampling_regularity=float(raw["sampling_regularity"]),
        subset_rows=raw["subset_rows"],
        positions=points,
    )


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
