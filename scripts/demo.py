#!/usr/bin/env python3
"""The default demo's input and its score.

    /usr/bin/python3 scripts/demo.py input OUT_DIR     # writes OUT_DIR/bunny_holes.ply
    /usr/bin/python3 scripts/demo.py score OUT_DIR FILLED.ply

The input is the glmark2 Stanford bunny scaled into the unit box, with holes cut at fixed
places (every vertex within a geodesic radius of a seed removed, as in the completion
benchmark), written as a PLY point cloud with the mesh's normals. The score compares a filled
cloud with the removed true surface: coverage, error, density and detail ratio (bench/README
protocol), and checks that no input point was lost or moved.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO / "addon"), str(REPO / "bench")]

import mend  # noqa: E402
from mendbench import holes, mesh, metrics  # noqa: E402

# Fixed demo holes: one of radius 0.1 and two of 0.05 (unit box), seeds from a fixed order.
HOLE_RADII = (0.1, 0.05, 0.05)
SEED = 3


def demo_cut() -> holes.Cut:
    bunny = mesh.bunny()
    graph = holes.edge_graph(bunny.vertices, bunny.faces)
    seeds = holes.choose_seeds(bunny, max(HOLE_RADII), len(HOLE_RADII), SEED, graph)
    distance = np.full((len(seeds), len(bunny.vertices)), np.inf)
    for row, (seed, radius) in enumerate(zip(seeds, HOLE_RADII)):
        near = holes.geodesic(graph, int(seed), limit=radius)
        distance[row] = np.where(near < radius, near, np.inf)
    removed_mask = np.isfinite(distance).any(axis=0)
    removed = np.flatnonzero(removed_mask)
    return holes.Cut(bunny, max(HOLE_RADII), seeds, np.flatnonzero(~removed_mask), removed,
                     np.argmin(distance[:, removed], axis=0))


def write_input(out_dir: Path) -> int:
    out_dir.mkdir(parents=True, exist_ok=True)
    cut = demo_cut()
    cloud = mend.PointCloud(positions=cut.input_positions, normals=cut.input_normals, attributes={})
    mend.write_ply(out_dir / "bunny_holes.ply", cloud)
    print(f"demo input: {out_dir / 'bunny_holes.ply'}: {len(cut.keep):,} points, {len(cut.removed):,} "
          f"removed in {len(HOLE_RADII)} holes of geodesic radius {', '.join(map(str, HOLE_RADII))}")
    return 0


def score(out_dir: Path, filled_path: Path) -> int:
    cut = demo_cut()
    filled = mend.read_ply(filled_path)
    flags = filled.attributes.get("mend_filled", filled.attributes.get("filled"))
    if flags is None:
        print(f"{filled_path} has no filled/mend_filled attribute", file=sys.stderr)
        return 3
    result = metrics.score(cut, filled.positions, flags)
    public = {key: value for key, value in result.items() if not key.startswith("_")}
    (out_dir / "demo_score.json").write_text(json.dumps(public, indent=2))
    print(f"input points lost: {result['lost']}, moved: {result['moved']}")
    print(f"added in the cut holes: {result['added']:,} (removed {result['removed']:,}; "
          f"density ratio {result['density_ratio']:.2f}); added elsewhere: {result['added_outside_cut_holes']}")
    print(f"coverage (removed surface within 2 spacings of an added point): {result['coverage']:.3f}")
    print(f"error to the true surface (unit box): max {result['max_error']:.2e}, mean {result['mean_error']:.2e}")
    print(f"detail ratio (roughness added / true): {result['detail_ratio']:.2f}")
    return 0 if result["lost"] == 0 and result["moved"] == 0 else 1


def main(argv: list[str]) -> int:
    if len(argv) >= 2 and argv[0] == "input":
        return write_input(Path(argv[1]))
    if len(argv) >= 3 and argv[0] == "score":
        return score(Path(argv[1]), Path(argv[2]))
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
