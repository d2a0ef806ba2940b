#!/usr/bin/python3
"""What detail of unknown phase costs in accuracy (see README, "Completion benchmark").

    /usr/bin/python3 bench/phase_oracle.py [--models plane sphere] [--radii 0.05 0.1]
        [--holes 1 3] [--seed 1] [--copies 8]

For each cut of the completion benchmark, Mend's smooth patch is given the surface's own true
relief, copied from another place on the same surface: the right amplitude and spectrum, but a
phase unrelated to the missing truth. That is the best any copy-based synthesis can do where
the rim does not fix the phase. Prints its mean error and detail ratio next to Mend's smooth
patch and Mend TR, with the benchmark's metrics.

Only height-field models qualify, where the relief at another place is known exactly. On the
plane it is z(x, y). On the sphere it is the radius over the direction from the centre (a
least-squares sphere fit); a copy is a random rotation that carries the hole at least 4 r away.
The copied heights minus their quadric over the hole are added along that height direction. They
fade in with a smoothstep over the first 3 spacings from the input, as Mend's rim taper does."""

import argparse
import sys
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from mendbench import holes, mesh, methods, metrics  # noqa: E402


def quadric_part(u, v, h):
    """The least-squares quadric in (u, v) of the heights h, evaluated at the points."""
    a = np.stack([u * u, u * v, v * v, u, v, np.ones_like(u)], axis=1)
    coef, *_ = np.linalg.lstsq(a, h, rcond=None)
    return a @ coef


def sphere_centre(points):
    """Least-squares sphere centre: |p|^2 = 2 c.p + k is linear in (c, k)."""
    a = np.c_[2.0 * points, np.ones(len(points))]
    sol, *_ = np.linalg.lstsq(a, (points * points).sum(axis=1), rcond=None)
    return sol[:3]


class HeightField:
    """The relief of a plane or sphere model as a height over a 2D domain."""

    def __init__(self, m):
        self.kind = m.name
        v = m.vertices
        if self.kind == "plane":
            self.domain = v[:, :2]
            self.height = v[:, 2]
        else:
            self.centre = sphere_centre(v)
            off = v - self.centre
            self.radius = np.linalg.norm(off, axis=1)
            self.domain = off / self.radius[:, None]
            self.height = self.radius
        self.tree = cKDTree(self.domain)

    def coordinates(self, p):
        """(domain coordinates, height direction) of positions p."""
        if self.kind == "plane":
            return p[:, :2], np.tile([0.0, 0.0, 1.0], (len(p), 1))
        off = p - self.centre
        d = off / np.linalg.norm(off, axis=1, keepdims=True)
        return d, d

    def sample(self, q):
        """The true height at domain coordinates q (inverse-distance of the 3 nearest vertices)."""
        dist, idx = self.tree.query(q, k=3)
        w = 1.0 / (dist + 1e-12)
        return (self.height[idx] * w).sum(axis=1) / w.sum(axis=1)

    def random_copy(self, q, radius, rng):
        """Domain coordinates q moved to a random place at least 4 * radius away."""
        if self.kind == "plane":
            centre = q.mean(axis=0)
            while True:
                shift = rng.uniform(-0.4, 0.4, 2)
                moved = centre + shift
                if np.linalg.norm(shift) > 4.0 * radius and np.all((moved > 0.15) & (moved < 0.85)):
                    return q + shift
        centre = q.mean(axis=0)
        centre /= np.linalg.norm(centre)
        while True:
            rot, _ = np.linalg.qr(rng.normal(size=(3, 3)))
            if np.linalg.det(rot) < 0:
                rot[:, 0] *= -1.0
            # geodesic distance on the sphere of the model's mean radius
            if np.arccos(np.clip((rot @ centre) @ centre, -1.0, 1.0)) * self.radius.mean() > 4.0 * radius:
                return q @ rot.T

    def tangent_uv(self, q):
        """Coordinates in a plane through the patch's mean domain point (for the quadric)."""
        if self.kind == "plane":
            c = q.mean(axis=0)
            return q[:, 0] - c[0], q[:, 1] - c[1]
        c = q.mean(axis=0)
        c /= np.linalg.norm(c)
        e1 = np.cross(c, [0.3, 0.5, 0.8])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(c, e1)
        return q @ e1, q @ e2


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--models", nargs="+", default=["plane", "sphere"], choices=["plane", "sphere"])
    ap.add_argument("--radii", nargs="+", type=float, default=[0.05, 0.1])
    ap.add_argument("--holes", nargs="+", type=int, default=[1, 3])
    ap.add_argument("--seed", type=int, default=1, help="seed of the hole centres (the benchmark's)")
    ap.add_argument("--copies", type=int, default=8, help="random copies per cut")
    args = ap.parse_args(argv)
    mend = methods._import_mend()
    rng = np.random.default_rng(12345)
    print("| model | r | holes | smooth err (1e-4) | TR err | TR detail | copy err (mean, range) "
          "| copy detail | copy / smooth | TR / smooth |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in args.models:
        m = mesh.load(name)
        field = HeightField(m)
        dist = metrics.TriangleDistance(m.vertices, m.faces)
        truth_tree = cKDTree(m.vertices)
        for r in args.radii:
            for count in args.holes:
                cut = holes.make_cut(m, r, count, args.seed)
                pos, nrm = cut.input_positions, cut.input_normals
                n = len(pos)
                spacing = metrics.mean_spacing(pos.astype(np.float64))
                input_tree = cKDTree(pos)
                smooth = mend.fill_holes(pos, nrm, detail=False)
                tr = mend.fill_holes(pos, nrm, detail=True)

                def score(added):
                    out = np.concatenate([pos, added.astype(np.float32)])
                    filled = np.r_[np.zeros(n), np.ones(len(added))]
                    return metrics.score(cut, out, filled, spacing=spacing, dist=dist, truth_tree=truth_tree)

                patch = smooth.positions[n:].astype(np.float64)
                hole_of = smooth.hole_id[n:]
                t = np.clip(input_tree.query(patch)[0] / (3.0 * spacing), 0.0, 1.0)
                fade = t * t * (3.0 - 2.0 * t)
                errors, details = [], []
                for _ in range(args.copies):
                    added = patch.copy()
                    for h in np.unique(hole_of):
                        k = hole_of == h
                        q, up = field.coordinates(patch[k])
                        u, v = field.tangent_uv(q)
                        relief = field.sample(field.random_copy(q, r, rng))
                        relief -= quadric_part(u, v, relief)
                        added[k] += (relief * fade[k])[:, None] * up
                    s = score(added)
                    errors.append(s["mean_error"])
                    details.append(s["detail_ratio"])
                s_smooth, s_tr = score(patch), score(tr.positions[n:].astype(np.float64))
                e0 = s_smooth["mean_error"]
                print(f"| {name} | {r} | {count} | {e0 * 1e4:.2f} | {s_tr['mean_error'] * 1e4:.2f} "
                      f"| {s_tr['detail_ratio']:.2f} | {np.mean(errors) * 1e4:.2f} "
                      f"({np.min(errors) * 1e4:.2f}-{np.max(errors) * 1e4:.2f}) | {np.mean(details):.2f} "
                      f"| {np.mean(errors) / e0:.2f} | {s_tr['mean_error'] / e0:.2f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
