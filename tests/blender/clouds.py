"""Test clouds on numpy alone (no bpy, so processes without Blender can use them too)."""

import numpy as np


def sphere_with_cap_cut(n=6600, cap=0.8):
    """A unit sphere (Fibonacci sampling, n points, radial normals) without the cap z >= cap:
    one hole, no border. Returns float32 (positions, normals)."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    r = np.sqrt(1.0 - z * z)
    phi = np.pi * (1.0 + 5.0 ** 0.5) * i
    points = np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1).astype(np.float32)
    points = points[points[:, 2] < cap]
    return np.ascontiguousarray(points), np.ascontiguousarray(points / np.linalg.norm(points, axis=1, keepdims=True))


def torus_mesh_with_holes(u=96, v=48, centres=((1.4, 0, 0), (-1.0, 0, 0.4)), radius=0.3):
    """A torus mesh (radii 1 and 0.4, u x v quads split in two, oriented outwards) without the
    triangles that have a vertex within radius of a centre, nor the vertices no triangle uses:
    two holes cut as faces. Returns (positions float32 (N, 3), triangles int32 (T, 3))."""
    a, b = np.meshgrid(np.arange(u) * 2 * np.pi / u, np.arange(v) * 2 * np.pi / v, indexing="ij")
    positions = np.stack([(1 + 0.4 * np.cos(b)) * np.cos(a), (1 + 0.4 * np.cos(b)) * np.sin(a), 0.4 * np.sin(b)],
                         axis=-1).reshape(-1, 3).astype(np.float32)
    i, j = np.meshgrid(np.arange(u), np.arange(v), indexing="ij")
    def at(i, j):
        return (i % u) * v + (j % v)
    quads = np.stack([at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)], axis=-1).reshape(-1, 4)
    faces = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    near = np.min(np.linalg.norm(positions[:, None, :] - np.asarray(centres)[None], axis=2), axis=1) < radius
    kept = faces[~near[faces].any(axis=1)]
    used = np.unique(kept)
    renumber = -np.ones(len(positions), np.int64)
    renumber[used] = np.arange(len(used))
    return np.ascontiguousarray(positions[used]), renumber[kept].astype(np.int32)
