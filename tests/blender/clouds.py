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
