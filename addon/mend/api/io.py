"""Point-cloud files on numpy arrays: PLY in and out (every property kept), OBJ in.

A :class:`PointCloud` read from a PLY file carries the file's metadata (format, comments,
property order, faces and other elements) in its opaque ``_ply`` field, so :func:`write_ply`
writes the same layout back. Coordinates stored as double in the file are also kept as float64
columns ``attributes["x"]`` (etc.): they are written instead of the float32 positions wherever
those still round to them, so nothing is lost.
"""

from __future__ import annotations

import dataclasses
import os
from typing import Optional

import numpy as np

from .. import _native

FORMATS = ("ascii", "binary_little_endian", "binary_big_endian")

_COLUMN_DTYPES = tuple(
    np.dtype(t) for t in (np.int8, np.uint8, np.int16, np.uint16, np.int32, np.uint32, np.float32, np.float64)
)


@dataclasses.dataclass(eq=False)
class PointCloud:
    """Points with optional normals and named per-point columns.

    positions: (N, 3) float32, C-ordered (converted on construction when needed).
    normals: (N, 3) float32 or None.
    attributes: name -> (N,) or (N, c) array of int8, uint8, int16, uint16, int32, uint32,
        float32 or float64 (bool is accepted and written as uint8). Order is kept.
    _ply: the PLY metadata of the file this cloud came from (opaque; None for a new cloud).
    """

    positions: np.ndarray
    normals: Optional[np.ndarray] = None
    attributes: dict = dataclasses.field(default_factory=dict)
    _ply: object = dataclasses.field(default=None, repr=False)

    def __post_init__(self):
        self.positions = _as_xyz(self.positions, "positions")
        if self.normals is not None:
            self.normals = _as_xyz(self.normals, "normals")
            if len(self.normals) != len(self.positions):
                raise ValueError(f"normals has {len(self.normals)} rows, positions have {len(self.positions)}")
        if not isinstance(self.attributes, dict):
            self.attributes = dict(self.attributes)

    def __len__(self) -> int:
        return len(self.positions)

    @property
    def ply_format(self) -> Optional[str]:
        """The format of the PLY file this cloud was read from, or None."""
        return self._ply.format if self._ply is not None else None

    @property
    def comments(self) -> list:
        """The header comments of the PLY file this cloud was read from."""
        return list(self._ply.comments) if self._ply is not None else []


def _as_xyz(array, name: str) -> np.ndarray:
    values = np.asarray(array)
    if values.ndim != 2 or values.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3), got {values.shape}")
    if not np.issubdtype(values.dtype, np.number):
        raise ValueError(f"{name} must be numeric, got dtype {values.dtype}")
    return np.ascontiguousarray(values, dtype=np.float32)


def _check_readable(path) -> str:
    path = os.fspath(path)
    if not os.path.exists(path):
        raise FileNotFoundError(2, "No such file", path)
    if os.path.isdir(path):
        raise IsADirectoryError(21, "Is a directory", path)
    return path


def _column(name: str, values, count: int) -> np.ndarray:
    column = np.asarray(values)
    if column.dtype == np.bool_:
        column = column.astype(np.uint8)
    if column.dtype not in _COLUMN_DTYPES:
        raise ValueError(
            f"attribute {name!r} has dtype {column.dtype}; PLY columns are int8, uint8, int16, uint16, "
            "int32, uint32, float32 or float64"
        )
    if column.ndim not in (1, 2) or len(column) != count:
        raise ValueError(f"attribute {name!r} must have shape ({count},) or ({count}, c), got {column.shape}")
    return np.ascontiguousarray(column)


def read_ply(path, keep_other_elements: bool = True) -> PointCloud:
    """Read a PLY file (ascii or binary, any properties) into a :class:`PointCloud`.

    x, y, z become positions and nx, ny, nz normals (when all three exist); every other vertex
    property becomes an attribute of its own dtype. ``keep_other_elements=False`` drops faces and
    other elements (less memory; write_ply then writes only the vertices).

    Raises FileNotFoundError for a missing file and mend.InputError (a ValueError) naming the
    element, row and property for a malformed one.
    """
    path = _check_readable(path)
    positions, normals, columns, metadata = _native.read_ply(path, bool(keep_other_elements))
    return PointCloud(positions=positions, normals=normals, attributes=dict(columns), _ply=metadata)


def write_ply(path, cloud: PointCloud, format: Optional[str] = None) -> None:
    """Write ``cloud`` as a PLY file.

    format: None (the format the cloud was read in, else binary_little_endian), "ascii",
    "binary_little_endian" or "binary_big_endian". A cloud read from a PLY file is written with
    the file's property order, types, comments and other elements; columns it no longer has are
    left out, new columns are appended, and an (N, c) column is written as name_0 .. name_{c-1}.

    Raises ValueError (mend.InputError) for an invalid cloud, OSError when the file cannot be
    written.
    """
    if not hasattr(cloud, "positions") or not hasattr(cloud, "attributes"):
        raise TypeError(f"write_ply(path, cloud, format=None): cloud must be a mend.PointCloud "
                        f"(mend.PointCloud(positions, normals)), got {type(cloud).__name__}")
    if format is not None and (not isinstance(format, str) or format not in FORMATS):
        shown = repr(format) if isinstance(format, str) else type(format).__name__
        raise ValueError(f"format must be None or one of {', '.join(FORMATS)}, got {shown}")
    positions = _as_xyz(cloud.positions, "positions")
    normals = None if cloud.normals is None else _as_xyz(cloud.normals, "normals")
    columns = [(str(name), _column(name, values, len(positions))) for name, values in cloud.attributes.items()]
    _native.write_ply(os.fspath(path), positions, normals, columns, getattr(cloud, "_ply", None), format)


def read_obj(path) -> tuple:
    """Read a Wavefront OBJ file: (PointCloud of its vertices, triangles (T, 3) int32).

    Polygons are fan-triangulated; normals are set when every vertex has one.
    """
    path = _check_readable(path)
    positions, normals, triangles = _native.read_obj(path)
    return PointCloud(positions=positions, normals=normals), triangles
