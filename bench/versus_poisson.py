#!/usr/bin/env python3
"""Whole `mend fill` process against Open3D's screened Poisson on the same input, side by side.

    /usr/bin/python3 bench/versus_poisson.py                 # 134k points, one hole, 3 repeats
    /usr/bin/python3 bench/versus_poisson.py --points 1000000 --repeats 1

The input is a bumpy unit sphere (radial bumps of 2% of the radius, as build/bin/mend_bench's)
with one round hole of 0.1 rad, written once as a binary PLY with normals. Mend: the wall time of
the `build/bin/mend fill in.ply -o out.ply` process (reading, detection, fill with detail,
writing). Poisson: Open3D's `create_from_point_cloud_poisson` (depth 9, one thread as in the
completion benchmark: on this 2-core machine its default threading runs slower) on the same
points and normals, timed around the call alone, so its interpreter start and file reading are
not counted against it. Prints the median of the repeats of each and their ratio. Uses Debian's
/usr/bin/python3 (Open3D and the mend module are installed for it by scripts/setup.sh).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "addon"))
import mend  # noqa: E402

CLI = REPO / "build" / "bin" / "mend"


def holed_sphere(points: int, hole_radius: float = 0.1, seed: int = 1):
    """Fibonacci points on a bumpy unit sphere without a cap of `hole_radius` rad around +x."""
    rng = np.random.default_rng(seed)
    bumps = rng.normal(size=(60, 3))
    bumps /= np.linalg.norm(bumps, axis=1)[:, None]
    i = np.arange(points)
    z = 1 - 2 * (i + 0.5) / points
    r = np.sqrt(1 - z * z)
    phi = np.pi * (3 - np.sqrt(5)) * i
    d = np.stack([r * np.cos(phi), r * np.sin(phi), z], 1)
    radius = 1 + 0.02 * sum(np.exp(-((d - b) ** 2).sum(1) / 0.01) for b in bumps)
    keep = d[:, 0] <= np.cos(hole_radius)
    return (d * radius[:, None])[keep].astype(np.float32), d[keep].astype(np.float32)


def time_mend(source: Path, target: Path) -> float:
    start = time.perf_counter()
    subprocess.run([str(CLI), "fill", str(source), "-o", str(target), "-q"], check=True, capture_output=True)
    return time.perf_counter() - start


def time_poisson(positions: np.ndarray, normals: np.ndarray) -> float:
    import open3d as o3d  # noqa: PLC0415

    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(positions.astype(np.float64)))
    cloud.normals = o3d.utility.Vector3dVector(normals.astype(np.float64))
    start = time.perf_counter()
    o3d.geometry.TriangleMesh.create_from_point_cloud_poisson(cloud, depth=9, n_threads=1)
    return time.perf_counter() - start


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--points", type=int, default=134_000, help="points of the complete sphere")
    parser.add_argument("--repeats", type=int, default=3, help="runs of each method (the median is shown)")
    args = parser.parse_args(argv)
    if not CLI.exists():
        print(f"{CLI} is missing: run scripts/setup.sh first", file=sys.stderr)
        return 2
    positions, normals = holed_sphere(args.points)
    with tempfile.TemporaryDirectory() as folder:
        source, target = Path(folder) / "in.ply", Path(folder) / "out.ply"
        mend.write_ply(source, mend.PointCloud(positions=positions, normals=normals))
        mend_times, poisson_times = [], []
        for _ in range(args.repeats):  # interleaved, so that a change of load hits both
            mend_times.append(time_mend(source, target))
            poisson_times.append(time_poisson(positions, normals))
    mend_s, poisson_s = statistics.median(mend_times), statistics.median(poisson_times)
    print(f"| input | points | Mend `fill` process (s) | Open3D Poisson d9 call (s) | Mend / Poisson |")
    print("|---|---|---|---|---|")
    print(f"| bumpy sphere, one hole of 0.1 rad | {len(positions):,} | {mend_s:.3f} | {poisson_s:.3f} |"
          f" {mend_s / poisson_s:.3f} |")
    print(f"\nmedians of {args.repeats} interleaved runs; Mend {', '.join(f'{t:.3f}' for t in mend_times)}; "
          f"Poisson {', '.join(f'{t:.3f}' for t in poisson_times)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
