#!/usr/bin/env python3
"""Writes the default demo input: the glmark2 Stanford bunny scaled into the unit box, with
holes cut at fixed places (geodesic radius along the mesh, as in the completion benchmark),
as a PLY point cloud with the mesh's normals. Also writes the removed true points, for scoring.

    /usr/bin/python3 scripts/make_demo_input.py out/demo
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO / "addon"), str(REPO / "bench")]

import mend  # noqa: E402
from mendbench import holes, mesh  # noqa: E402

# Fixed demo holes: two of radius 0.05 and one of 0.1 (unit box), from a fixed seed.
HOLE_RADII = (0.1, 0.05, 0.05)
SEED = 3


def main(out_dir: str) -> int:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    bunny = mesh.bunny()
    graph = holes.edge_graph(bunny.vertices, bunny.faces)
    seeds = holes.choose_seeds(bunny, max(HOLE_RADII), len(HOLE_RADII), SEED, graph)
    removed_mask = np.zeros(len(bunny.vertices), dtype=bool)
    for seed, radius in zip(seeds, HOLE_RADII):
        removed_mask |= holes.geodesic(graph, int(seed), limit=radius) < radius
    keep = np.flatnonzero(~removed_mask)
    cloud = mend.PointCloud(
        positions=np.ascontiguousarray(bunny.vertices[keep], dtype=np.float32),
        normals=np.ascontiguousarray(bunny.normals[keep], dtype=np.float32),
        attributes={},
    )
    mend.write_ply(out / "bunny_holes.ply", cloud)
    truth = mend.PointCloud(
        positions=np.ascontiguousarray(bunny.vertices[removed_mask], dtype=np.float32),
        normals=np.ascontiguousarray(bunny.normals[removed_mask], dtype=np.float32),
        attributes={},
    )
    mend.write_ply(out / "bunny_removed.ply", truth)
    info = {"points": int(len(keep)), "removed": int(removed_mask.sum()), "seeds": seeds.tolist(),
            "radii": list(HOLE_RADII)}
    (out / "demo_input.json").write_text(json.dumps(info, indent=2))
    print(f"demo input: {out / 'bunny_holes.ply'}: {len(keep):,} points, "
          f"{int(removed_mask.sum()):,} removed in {len(HOLE_RADII)} holes (radii {HOLE_RADII})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else str(REPO / "out" / "demo")))
