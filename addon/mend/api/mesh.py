"""Hole filling on triangle meshes: the holes are the loops of the mesh's boundary edges, filled
by the cloud pipeline (smooth patch, synthesized detail), and each patch's points are stitched
to its loop with new triangles (a disk sharing the loop's edges, oriented like the mesh).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable, Optional

import numpy as np

from .. import _native
from ._validate import as_normals, as_points
from .fill import FillResult, _columns, _result_fields, _selection
from .holes import HoleDetection, _detection
from .options import option_table

__all__ = ["MeshFillResult", "detect_mesh_holes", "fill_mesh_holes"]


@dataclass
class MeshFillResult(FillResult):
    """Result of :func:`fill_mesh_holes`: the N input vertices first (unchanged), then the M new
    ones; ``faces`` are the new triangles only (append them to the input's faces)."""

    faces: np.ndarray = None  #: (K, 3) int32 vertex rows of the new triangles
    face_source: np.ndarray = None  #: (K,) int32: per new triangle an input face beside its hole
    #: per filled hole: vertices, triangles, dropped, min_angle, median_angle (degrees),
    #: open_edges, crossing, error
    stitched: list = field(default_factory=list)
    input_mesh: dict = field(default_factory=dict)  #: topology of the input (boundary, non-manifold, ...)
    output_mesh: dict = field(default_factory=dict)  #: topology of the filled mesh


def _faces(faces, vertex_count: int) -> np.ndarray:
    array = np.asarray(faces)
    if array.ndim != 2 or array.shape[1] != 3:
        raise ValueError(f"faces must be a (F, 3) array of vertex rows, got shape {array.shape}")
    if array.size and not np.issubdtype(array.dtype, np.integer):
        raise ValueError(f"faces must be integers, got {array.dtype}")
    if array.size and (array.min() < 0 or array.max() >= vertex_count):
        raise ValueError(f"faces name vertices outside 0..{vertex_count - 1}")
    return np.ascontiguousarray(array, dtype=np.int32)


def detect_mesh_holes(positions, faces, normals=None, *, progress=None, **options) -> HoleDetection:
    """Find the holes of a triangle mesh: the loops of its boundary edges (no probability
    needed), told hole or outer border by the surface's closure as for clouds.

    :param positions: (N, 3) vertex positions.
    :param faces: (F, 3) vertex rows of the triangles.
    :param normals: (N, 3) oriented vertex normals; the faces' area-weighted normals when None.
    :param progress: a :class:`mend.Progress` for progress and cancellation.
    :param options: detection options by name (see :data:`mend.OPTIONS`).
    :returns: a :class:`mend.HoleDetection` (boundary_probability 1 on loop vertices, 0
        elsewhere) whose ``mesh`` is the topology report: triangles, edges, boundary_edges,
        non_manifold_edges, non_manifold_vertices, inconsistent_edges, degenerate_triangles,
        duplicate_triangles, welded_vertices, open_chains, chains_closed_along_seams (chains of
        boundary edges closed into a hole along a seam of non-manifold edges). Defects are
        reported, never fatal.
    """
    points = as_points(positions)
    normal_array = None if normals is None else as_normals(normals, len(points))
    raw = _native.detect_mesh_holes(points, _faces(faces, len(points)), normal_array, dict(options), progress)
    return _detection(raw, points)


def fill_mesh_holes(positions, faces, normals=None, attributes: Optional[dict] = None, *,
                    holes: Optional[Iterable[int]] = None, min_diameter: Optional[float] = None,
                    max_diameter: Optional[float] = None, detection: Optional[HoleDetection] = None,
                    progress=None, **options) -> MeshFillResult:
    """Fill the holes of a triangle mesh with stitched, detailed patches.

    :param positions: (N, 3) vertex positions.
    :param faces: (F, 3) vertex rows of the triangles (int32 is passed without a copy).
    :param normals: (N, 3) oriented vertex normals; the faces' area-weighted normals when None.
    :param attributes: name -> (N,) or (N, c) vertex columns, extended to the new vertices.
    :param holes: loop ids to fill (largest perimeter first, as the CLI's ``detect`` lists them).
    :param min_diameter, max_diameter: fill only holes within these diameters (scene units).
    :param detection: the :func:`detect_mesh_holes` of this mesh: its loops are filled without
        detecting again.
    :param progress: a :class:`mend.Progress` for progress and cancellation.
    :param options: any option of :data:`mend.OPTIONS` by name.
    :returns: a :class:`MeshFillResult`: the new vertices' rows after the input's, the new
        faces, and per hole the stitch's figures (triangle angles, open edges, crossings).
    :raises ValueError: bad input, an unknown hole id, an unknown option or one out of range.
    """
    points = as_points(positions)
    triangles = _faces(faces, len(points))
    normal_array = None if normals is None else as_normals(normals, len(points))
    ids, lower, upper = _selection(holes, min_diameter, max_diameter)
    native_detection = None
    if detection is not None:
        native_detection = getattr(detection, "_native", None)
        if native_detection is None or getattr(detection, "mesh", None) is None:
            raise ValueError("detection must be the HoleDetection that mend.detect_mesh_holes returned")
    native = _native.fill_mesh_holes(points, triangles, normal_array, _columns(attributes, len(points)),
                                     native_detection, ids, lower, upper, dict(options), progress)
    return MeshFillResult(
        **_result_fields(native, len(points)),
        faces=native["faces"],
        face_source=native["face_source"],
        stitched=list(native["stitched"]),
        input_mesh=dict(native["input_mesh"]),
        output_mesh=dict(native["output_mesh"]),
    )


fill_mesh_holes.__doc__ += "\n" + option_table("fill") + "\n"
detect_mesh_holes.__doc__ += "\n" + option_table("detect") + "\n"
