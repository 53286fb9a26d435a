"""An independent numpy model of cube-map sampling, written from the GL specification.

Table 8.19 of the OpenGL 4.5 core specification: the major axis picks the face, then
s = (sc / |ma| + 1) / 2 and t = (tc / |ma| + 1) / 2. Nothing here imports the engine.
"""

from __future__ import annotations

import numpy as np


def cube_lookup(directions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Map directions (..., 3) to (face index in GL order, s, t)."""
    d = np.asarray(directions, dtype=np.float64)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    ax, ay, az = np.abs(x), np.abs(y), np.abs(z)
    face = np.where(
        (ax >= ay) & (ax >= az),
        np.where(x >= 0, 0, 1),
        np.where(ay >= az, np.where(y >= 0, 2, 3), np.where(z >= 0, 4, 5)),
    )
    sc = np.choose(face, [-z, z, x, x, x, -x])
    tc = np.choose(face, [-y, -y, z, -z, -y, -y])
    ma = np.choose(face, [ax, ax, ay, ay, az, az])
    return face, (sc / ma + 1.0) / 2.0, (tc / ma + 1.0) / 2.0


def camera_to_world(yaw_deg: float, pitch_deg: float) -> np.ndarray:
    """World-from-camera rotation for yaw about +Y then pitch about +X (3x3)."""
    y, p = np.radians(yaw_deg), np.radians(pitch_deg)
    ry = np.array([[np.cos(y), 0, np.sin(y)], [0, 1, 0], [-np.sin(y), 0, np.cos(y)]])
    rx = np.array([[1, 0, 0], [0, np.cos(p), -np.sin(p)], [0, np.sin(p), np.cos(p)]])
    return ry @ rx


def pixel_directions(width: int, height: int, fov_deg: float, yaw: float, pitch: float):
    """World direction through each pixel centre, rows top first: (height, width, 3)."""
    tan_half = np.tan(np.radians(fov_deg) / 2.0)
    aspect = width / height
    xs = ((np.arange(width) + 0.5) / width * 2.0 - 1.0) * tan_half * aspect
    ys = (1.0 - (np.arange(height) + 0.5) / height * 2.0) * tan_half
    gx, gy = np.meshgrid(xs, ys)
    eye = np.stack([gx, gy, -np.ones_like(gx)], axis=-1)
    return eye @ camera_to_world(yaw, pitch).T
