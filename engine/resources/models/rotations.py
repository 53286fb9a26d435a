"""Quaternions in bulk: glTF's rotations (x, y, z, w) to the engine's Euler degrees.

Instances (EXT_mesh_gpu_instancing) and animation channels carry many rotations at once;
these are the vectorised forms of ``geometry.quaternion_matrix`` and ``geometry.euler_xyz``.
"""

from __future__ import annotations

import numpy as np


def quaternion_matrices(q: np.ndarray) -> np.ndarray:
    """(n, 3, 3) rotations of (n, 4) quaternions (normalised here; zero gives identity)."""
    q = np.asarray(q, dtype=np.float64).reshape(-1, 4)
    norm = np.linalg.norm(q, axis=1, keepdims=True)
    q = np.where(norm > 1e-30, q / np.maximum(norm, 1e-30), [0.0, 0.0, 0.0, 1.0])
    x, y, z, w = q.T
    out = np.empty((q.shape[0], 3, 3))
    out[:, 0] = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], 1)
    out[:, 1] = np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], 1)
    out[:, 2] = np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], 1)
    return out


def euler_degrees(rotations: np.ndarray) -> np.ndarray:
    """(n, 3) degrees about X, then Y, then Z whose Rz @ Ry @ Rx is each (3, 3) rotation."""
    r = np.asarray(rotations, dtype=np.float64).reshape(-1, 3, 3)
    cy = np.hypot(r[:, 0, 0], r[:, 1, 0])
    y = np.arctan2(-r[:, 2, 0], cy)
    regular = cy > 1e-9
    x = np.where(regular, np.arctan2(r[:, 2, 1], r[:, 2, 2]), np.arctan2(-r[:, 1, 2], r[:, 1, 1]))
    z = np.where(regular, np.arctan2(r[:, 1, 0], r[:, 0, 0]), 0.0)
    return np.degrees(np.stack([x, y, z], axis=1))


def quaternions_to_euler(q: np.ndarray) -> np.ndarray:
    """(n, 3) Euler degrees of (n, 4) glTF quaternions."""
    return euler_degrees(quaternion_matrices(q))
