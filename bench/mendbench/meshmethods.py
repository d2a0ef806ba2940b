"""The fills compared on meshes. Each gives the output vertices (the input's rows first), the
new faces and, per new face, the loop it closes; Mend's run in a child process (:mod:`worker`,
through :func:`mend_fill`), the flat fill in the benchmark's own process (numpy only)."""

from __future__ import annotations

import numpy as np

from . import flatfill

# name -> (label for tables, kind, options of mend.fill_mesh_holes)
METHODS = {
    "mend-smooth": ("Mend smooth", "mend", {"detail": False}),
    "mend-tr": ("Mend TR", "mend", {"detail": True}),
    "flat": ("flat fill", "flat", {}),
}
DEFAULT_METHODS = ["mend-smooth", "mend-tr", "flat"]


def mend_fill(positions: np.ndarray, faces: np.ndarray, options: dict) -> dict:
    """Mend's mesh fill on its defaults but ``options`` (every loop detection calls a hole is
    filled, as for clouds): detection and fill, as the API returns them, in plain arrays."""
    from .methods import _import_mend  # noqa: PLC0415

    mend = _import_mend()
    det = mend.detect_mesh_holes(positions, faces)
    res = mend.fill_mesh_holes(positions, faces, detection=det, **options)
    return {
        "positions": np.asarray(res.positions), "normals": np.asarray(res.normals),
        "filled": np.asarray(res.filled).astype(np.uint8), "hole_id": np.asarray(res.hole_id),
        "faces": np.asarray(res.faces, dtype=np.int64).reshape(-1, 3),
        "loops": [{"id": int(lp.id), "kind": str(lp.kind), "points": np.asarray(lp.points, np.int64)}
                  for lp in det.loops],
        "filled_loops": [int(h["id"]) for h in res.holes],
        "stitched": [dict(s) for s in res.stitched],
        "timings": {str(k): float(v) for k, v in dict(res.timings).items()},
        "warnings": list(res.warnings),
    }


def loop_owners(loops: list, hole_loops: list, hole_vertices: list | None = None) -> dict:
    """{loop id: cut hole} for Mend's loops: the hole whose cut loops hold most of the loop's
    points (input rows), -1 when none does (a loop of the model's own). ``hole_vertices``, per
    hole the rows on its cut edges, counts too: a rim that runs along a seam of non-manifold
    edges makes no loop of the cut's own."""
    owner = {}
    sets = [set(np.concatenate(ls).tolist()) if ls else set() for ls in hole_loops]
    if hole_vertices is not None:
        sets = [a | b for a, b in zip(sets, hole_vertices)]
    for lp in loops:
        pts = lp["points"].tolist()
        share = [sum(p in s for p in pts) for s in sets]
        best = int(np.argmax(share)) if share else -1
        owner[lp["id"]] = best if share and share[best] * 2 >= len(pts) else -1
    return owner


def face_holes(new_faces: np.ndarray, hole_id: np.ndarray, owner: dict) -> np.ndarray:
    """The cut hole each new face closes: its corners' loop id (hole_id on new and rim rows;
    the largest of the three, as a corner off the patch has -1), through ``owner``."""
    if len(new_faces) == 0:
        return np.zeros(0, np.int64)
    loop = np.asarray(hole_id, np.int64)[new_faces].max(axis=1)
    table = np.full(max(max(owner, default=0), int(loop.max())) + 2, -1, dtype=np.int64)
    for lid, h in owner.items():
        table[lid] = h
    return np.where(loop >= 0, table[loop], -1)


def flat(positions: np.ndarray, hole_loops: list) -> dict:
    """Ear clipping of every cut hole's loops (:mod:`flatfill`): no new vertex."""
    faces, holes, stats = [], [], []
    for h, loops in enumerate(hole_loops):
        f, st = flatfill.flat_fill(positions, loops)
        faces.append(f)
        holes.append(np.full(len(f), h, np.int64))
        stats += [{"hole": h, "triangles": t, "forced": k} for t, k in st]
    return {"positions": np.asarray(positions), "faces": np.concatenate(faces) if faces else np.zeros((0, 3), np.int64),
            "face_hole": np.concatenate(holes) if holes else np.zeros(0, np.int64), "loops_stats": stats}
