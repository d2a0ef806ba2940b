"""The bpy-free Python API of Mend, on numpy arrays.

Positions are C-ordered float32 (N, 3) arrays; other inputs are converted with a clear error
when that is impossible. Long calls release the GIL and accept ``progress=mend.Progress()``.
"""

from .._native import Cancelled, InputError, Progress, __version__
from .geometry import (
    compute_normals,
    knn,
    mean_curvature,
    mean_spacing,
    nearest_distances,
)
from .io import PointCloud, read_obj, read_ply, write_ply
from .options import OPTIONS, Option, check_options
from .holes import *  # noqa: F401,F403
from . import holes as _holes
from .fill import *  # noqa
from .mesh import *  # noqa

__all__ = [
    "Cancelled",
    "InputError",
    "OPTIONS",
    "Option",
    "PointCloud",
    "Progress",
    "__version__",
    "check_options",
    "compute_normals",
    "knn",
    "mean_curvature",
    "mean_spacing",
    "nearest_distances",
    "read_obj",
    "read_ply",
    "write_ply",
] + list(getattr(_holes, "__all__", []))
__all__ += ["FillResult", "fill_holes", "MeshFillResult", "detect_mesh_holes", "fill_mesh_holes"]
