"""The completions compared. A method maps (input positions (N,3) float32, normals (N,3)) to
(output positions (N+M,3), output normals (N+M,3), filled mask (N+M,) with 1 on added rows,
timings {stage: seconds}, stats {"iterations": the texture optimization's iterations per hole
filled with detail} for Mend, empty for the others). Methods run in a child process (see
:mod:`worker`), so a crash, a leak or the memory of one method cannot touch the others or the
scores."""

from __future__ import annotations

import inspect
import os
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
# the add-on folder holding the `mend` package (override to benchmark another checkout)
ADDON = Path(os.environ.get("MENDBENCH_ADDON", REPO / "addon"))

# name -> (label for tables, kind, keyword arguments)
METHODS = {
    "truth": ("truth (removed vertices)", "oracle", {}),
    # the calibration of the phase-free scores: the truth with its core's relief permuted
    "shuffled": ("truth, relief shuffled", "oracle", {"shuffled": True}),
    "mend-smooth": ("Mend smooth", "mend", {"detail": False}),
    "mend-tr": ("Mend TR", "mend", {"detail": True, "operator": "trilateral"}),
    "mend-lp": ("Mend LP", "mend", {"detail": True, "operator": "laplacian"}),
    "poisson": ("Open3D Poisson d9", "poisson", {"depth": 9}),
}
#: what a run compares by default: both calibrations, the smooth patch, Mend's default detail
#: (trilateral) and Poisson; LP is on request (--methods)
DEFAULT_METHODS = ["truth", "shuffled", "mend-smooth", "mend-tr", "poisson"]
# extra fill_holes options for the detail methods, as JSON (to measure a variant without editing)
_EXTRA = os.environ.get("MENDBENCH_DETAIL_OPTIONS")
if _EXTRA:
    import json  # noqa: PLC0415

    for _name in ("mend-tr", "mend-lp"):
        METHODS[_name] = (METHODS[_name][0], METHODS[_name][1], {**METHODS[_name][2], **json.loads(_EXTRA)})
# extra fill_holes options for every Mend method (e.g. {"seed": 2}), as JSON
_EXTRA_ALL = os.environ.get("MENDBENCH_MEND_OPTIONS")
if _EXTRA_ALL:
    import json  # noqa: PLC0415

    for _name in ("mend-smooth", "mend-tr", "mend-lp"):
        METHODS[_name] = (METHODS[_name][0], METHODS[_name][1], {**METHODS[_name][2], **json.loads(_EXTRA_ALL)})


def _import_mend():
    if str(ADDON) not in sys.path:
        sys.path.insert(0, str(ADDON))
    import mend  # noqa: PLC0415

    return mend


def availability(name: str) -> tuple[bool, str]:
    """(available, reason). Checked in the parent without running anything."""
    kind, kwargs = METHODS[name][1], METHODS[name][2]
    if kind == "oracle":
        return True, ""
    if kind == "poisson":
        try:
            import open3d  # noqa: F401,PLC0415
        except Exception as exc:  # noqa: BLE001
            return False, f"open3d not importable ({type(exc).__name__})"
        return True, ""
    try:
        mend = _import_mend()
    except Exception as exc:  # noqa: BLE001
        return False, f"import mend failed: {type(exc).__name__}: {exc}"
    fill = getattr(mend, "fill_holes", None)
    if fill is None:
        return False, "mend.fill_holes does not exist"
    try:
        params = inspect.signature(fill).parameters
    except (TypeError, ValueError):
        return True, ""
    var_kw = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())
    missing = [k for k in kwargs if k not in params and not var_kw]
    if missing:
        return False, f"mend.fill_holes has no option {', '.join(missing)}"
    return True, ""


class NotAvailable(Exception):
    """The method exists but refuses the requested options (e.g. operator not implemented)."""


def run(name: str, positions: np.ndarray, normals: np.ndarray, oracle: dict | None = None):
    kind, kwargs = METHODS[name][1], METHODS[name][2]
    if kind == "oracle":
        key = "shuffled_positions" if kwargs.get("shuffled") else "removed_positions"
        rp = np.asarray(oracle[key], dtype=np.float32)
        rn = np.asarray(oracle["removed_normals"], dtype=np.float32)
        out = np.concatenate([positions, rp])
        filled = np.concatenate([np.zeros(len(positions), np.uint8), np.ones(len(rp), np.uint8)])
        return out, np.concatenate([normals, rn]), filled, {}, {}
    if kind == "poisson":
        return _poisson(positions, normals, **kwargs)
    mend = _import_mend()
    try:
        res = mend.fill_holes(positions, normals, **kwargs)
    except (NotImplementedError, TypeError) as exc:
        raise NotAvailable(f"{type(exc).__name__}: {exc}") from exc
    except ValueError as exc:
        if "operator" in str(exc) or "detail" in str(exc):
            raise NotAvailable(f"ValueError: {exc}") from exc
        raise
    get = (lambda k: res[k]) if isinstance(res, dict) else (lambda k: getattr(res, k))
    timings = {}
    try:
        timings = {str(k): float(v) for k, v in dict(get("timings")).items()}
    except Exception:  # noqa: BLE001
        pass
    stats = {}
    try:
        stats["iterations"] = [int(h["detail_iterations"]) for h in get("holes") if h.get("detail")]
    except Exception:  # noqa: BLE001
        pass
    try:
        stats["filled"] = [int(h["id"]) for h in get("holes")]
    except Exception:  # noqa: BLE001
        pass
    return (np.asarray(get("positions")), np.asarray(get("normals")),
            np.asarray(get("filled")).astype(np.uint8).reshape(-1), timings, stats)


def loop_reason(loop) -> str:
    """Why detection gave a loop its kind: the library's own reason when it reports one, else
    the side score's rule (> 0: the missing surface is inside the loop, a hole; < 0: outside,
    a border; near 0: by size)."""
    reason = getattr(loop, "reason", None)
    if reason:
        return str(reason)
    return f"side score {loop.side_score:+.2f}"


def loops(mend, positions, normals, **options) -> list:
    """Every loop :func:`mend.detect_holes` finds (default options unless given): kind, reason,
    size and points (indices into ``positions``)."""
    return loops_of(mend.detect_holes(positions, normals, **options))


def loops_of(detection) -> list:
    """The loops of a detection as :func:`loops` gives them."""
    return [{"id": int(loop.id), "kind": str(loop.kind), "reason": loop_reason(loop),
             "points": np.asarray(loop.points, dtype=np.int64), "diameter": float(loop.diameter),
             } for loop in detection.loops]


def _poisson(positions, normals, depth=9):
    """Screened Poisson (Open3D) over the whole holed cloud. The output is the input followed by
    every Poisson vertex; the scorer keeps those in the cut holes (nearest vertex of the true mesh
    is a removed one: closer to the removed vertices than to any remaining input point)."""
    import time  # noqa: PLC0415

    import open3d as o3d  # noqa: PLC0415

    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(positions.astype(np.float64)))
    pcd.normals = o3d.utility.Vector3dVector(normals.astype(np.float64))
    t = time.perf_counter()
    # one thread: on this 2-core machine Open3D's default (all threads) runs 3-5x slower
    m, _ = o3d.geometry.TriangleMesh.create_from_point_cloud_poisson(pcd, depth=depth,
                                                                      n_threads=1)
    t_poisson = time.perf_counter() - t
    m.compute_vertex_normals()
    v = np.asarray(m.vertices, dtype=np.float32)
    n = np.asarray(m.vertex_normals, dtype=np.float32)
    out = np.concatenate([positions, v])
    filled = np.concatenate([np.zeros(len(positions), np.uint8), np.ones(len(v), np.uint8)])
    return out, np.concatenate([normals, n]), filled, {"poisson": t_poisson}, {}


def threads_note() -> str:
    return f"{os.cpu_count()} cpus"
