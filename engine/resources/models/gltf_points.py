"""Points and lines primitives (glTF modes 0-3) as meshes drawn with GL_POINTS / GL_LINES.

Lines and points have no surface to light: without normals they are drawn unlit, in
their base colour, as the glTF sample viewer and three.js draw them. Line loops and
strips keep their own GL mode, so nothing is expanded.
"""

from __future__ import annotations

import numpy as np

from engine.resources.meshes import MeshData
from engine.resources.models import geometry

MODES = {0: "points", 1: "lines", 2: "line_loop", 3: "line_strip"}


def point_line_mesh(
    mode: int,
    positions: np.ndarray,
    normals: np.ndarray | None,
    texcoords: np.ndarray | None,
    colours: np.ndarray | None,
    indices: np.ndarray | None,
) -> MeshData:
    """A mesh of ``MODES[mode]`` in the engine's conventions (v flipped, sRGB colours)."""
    count = positions.shape[0]
    if normals is None:
        normals = np.tile(np.array([0.0, 1.0, 0.0], dtype=np.float32), (count, 1))
    normals = geometry.normalised(normals, (0.0, 1.0, 0.0)).astype(np.float32)
    uv = np.zeros((count, 2), np.float32) if texcoords is None else np.array(texcoords, np.float32)
    uv[:, 1] = 1.0 - uv[:, 1] if texcoords is not None else 0.0
    rgba = np.ones((count, 4), dtype=np.float32)
    if colours is not None:
        rgba[:, :3] = geometry.linear_to_srgb(colours[:, :3])
        if colours.shape[1] == 4:
            rgba[:, 3] = np.clip(colours[:, 3], 0.0, 1.0)
    tangents = np.hstack([geometry.any_orthogonal(normals), np.ones((count, 1))])
    kept = None
    if indices is not None:
        kept = np.ascontiguousarray(indices, dtype=np.uint32)
        if MODES[mode] == "lines":
            kept = kept[: kept.size - kept.size % 2]
    return MeshData(
        np.ascontiguousarray(positions, dtype=np.float32),
        normals,
        np.ascontiguousarray(tangents, dtype=np.float32),
        np.ascontiguousarray(uv),
        rgba,
        kept,
        MODES[mode],
    )
