"""Cascaded shadow-map maths: splits, slice spheres, texel-snapped light matrices (no GL).

**Splits.** The view from ``near`` to ``distance`` is cut by the *practical split
scheme* (Zhang et al., "Parallel-split shadow maps"): split ``i`` of ``n`` is
``lambda * near * (distance / near) ** (i / n) + (1 - lambda) * (near + (distance - near)
* i / n)``, a mix of the logarithmic split (the same texels per pixel everywhere, but tiny
first slices) and the even one. ``lambda`` 0.75 gives the near slice a few tens of units.

**Stable cascades.** Each slice of the camera's frustum is wrapped in its smallest
bounding sphere. The sphere's radius depends on the projection alone, so turning the
camera never changes a cascade's size; its centre, taken into the light's frame (a
rotation only, about the world's origin), is snapped to whole texels of the map, so
moving the camera moves the map by whole texels and a shadow's edge stays put: no
shimmer. The depth range reaches from the far side of the sphere back toward the light
far enough to hold every caster (``reach``), quantised so it too changes rarely.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DEPTH_QUANTUM = 16.0  # world units the depth range snaps to (a changed range redraws a map)


@dataclass(frozen=True)
class Cascade:
    """One cascade: where it is, how the light sees it, and how receivers find it."""

    near: float  # view depth where the slice starts
    far: float  # and ends
    centre: np.ndarray  # the slice's bounding sphere, world space
    radius: float
    view: np.ndarray  # world -> light space (rotation only)
    projection: np.ndarray  # light space -> clip, orthographic, texel-snapped
    texel: float  # world size of one texel
    depth_range: float  # world units from the map's near plane to its far plane

    @property
    def matrix(self) -> np.ndarray:
        """World -> clip of the cascade's map: ``projection @ view``."""
        return self.projection @ self.view


def practical_splits(near: float, distance: float, count: int, lam: float) -> np.ndarray:
    """``count + 1`` view depths from ``near`` to ``distance`` (see the module's doc)."""
    near = max(float(near), 1e-4)
    distance = max(float(distance), near * 1.001)
    i = np.arange(count + 1, dtype=np.float64) / count
    logarithmic = near * (distance / near) ** i
    even = near + (distance - near) * i
    splits = lam * logarithmic + (1.0 - lam) * even
    splits[0], splits[-1] = near, distance
    return splits


def slice_sphere(near: float, far: float, tan_x: float, tan_y: float) -> tuple[float, float]:
    """The smallest sphere around the frustum slice ``near..far``: (depth of its centre on
    the view axis, radius). ``tan_x`` and ``tan_y`` are the tangents of the half angles."""
    k2 = tan_x * tan_x + tan_y * tan_y
    centre = 0.5 * (far + near) * (1.0 + k2)
    if centre >= far:  # a wide slice: the far cap's own circle holds it all
        return far, far * float(np.sqrt(k2))
    radius = float(np.sqrt((far - centre) ** 2 + far * far * k2))
    return centre, radius


def light_rotation(direction: np.ndarray) -> np.ndarray:
    """World -> light space: a rotation about the origin looking along ``direction``."""
    forward = np.asarray(direction, dtype=np.float64)
    forward = forward / np.linalg.norm(forward)
    up = np.array([0.0, 1.0, 0.0]) if abs(forward[1]) < 0.99 else np.array([1.0, 0.0, 0.0])
    right = np.cross(forward, up)
    right /= np.linalg.norm(right)
    true_up = np.cross(right, forward)
    view = np.eye(4)
    view[0, :3], view[1, :3], view[2, :3] = right, true_up, -forward
    return view


def orthographic(left: float, right: float, bottom: float, top: float, near: float, far: float):
    """OpenGL's glOrtho: ``near``/``far`` are distances along the view's -Z."""
    m = np.eye(4)
    m[0, 0] = 2.0 / (right - left)
    m[1, 1] = 2.0 / (top - bottom)
    m[2, 2] = -2.0 / (far - near)
    m[0, 3] = -(right + left) / (right - left)
    m[1, 3] = -(top + bottom) / (top - bottom)
    m[2, 3] = -(far + near) / (far - near)
    return m


def fit_cascade(
    near: float,
    far: float,
    camera_view: np.ndarray,
    tan_x: float,
    tan_y: float,
    rotation: np.ndarray,
    resolution: int,
    reach: float,
) -> Cascade:
    """The cascade for the view slice ``near..far``, snapped to its map's texels.

    ``reach`` is how far toward the light from the sphere's centre casters may lie (the
    depth range starts there, and never closer than the sphere's own edge).
    """
    depth, radius = slice_sphere(near, far, tan_x, tan_y)
    radius = float(np.ceil(radius * 16.0) / 16.0)  # no float noise in the size
    eye_to_world = np.linalg.inv(np.asarray(camera_view, dtype=np.float64))
    centre = (eye_to_world @ np.array([0.0, 0.0, -depth, 1.0]))[:3]
    # One texel to spare each side: snapping moves the centre by up to one.
    texel = 2.0 * radius / max(resolution - 2, 1)
    half = radius + texel
    light_centre = rotation[:3, :3] @ centre
    snapped = np.floor(light_centre[:2] / texel) * texel  # whole texels: no shimmer
    along = -light_centre[2]  # distance along the light's direction
    back = max(reach, radius)
    near_depth = np.floor((along - back) / DEPTH_QUANTUM) * DEPTH_QUANTUM
    far_depth = np.ceil((along + radius) / DEPTH_QUANTUM) * DEPTH_QUANTUM
    x, y = float(snapped[0]), float(snapped[1])
    projection = orthographic(x - half, x + half, y - half, y + half, near_depth, far_depth)
    return Cascade(
        near=float(near),
        far=float(far),
        centre=centre,
        radius=radius,
        view=rotation,
        projection=projection,
        texel=texel,
        depth_range=float(far_depth - near_depth),
    )


def frustum_tangents(projection: np.ndarray) -> tuple[float, float, float, float]:
    """(tan of the half angle across, up, near plane, far plane) of a perspective matrix."""
    p = np.asarray(projection, dtype=np.float64)
    c, d = p[2, 2], p[2, 3]
    near = d / (c - 1.0)
    far = d / (c + 1.0) if c != -1.0 else 1e6
    return 1.0 / p[0, 0], 1.0 / p[1, 1], float(near), float(far)


def cascades_for(
    camera_view: np.ndarray,
    camera_projection: np.ndarray,
    direction: np.ndarray,
    count: int,
    distance: float,
    lam: float,
    resolution: int,
    reach: float,
) -> list[Cascade]:
    """Every cascade of a sun for a camera (see the module's doc)."""
    tan_x, tan_y, near, far = frustum_tangents(camera_projection)
    splits = practical_splits(near, min(distance, far), count, lam)
    rotation = light_rotation(direction)
    return [
        fit_cascade(
            float(splits[i]),
            float(splits[i + 1]),
            camera_view,
            tan_x,
            tan_y,
            rotation,
            resolution,
            reach,
        )  # fmt: skip
        for i in range(count)
    ]


def atlas_layout(count: int) -> tuple[int, int]:
    """(columns, rows) of the atlas tiles for ``count`` cascades: 1x1, 2x1, 2x2."""
    columns = 1 if count == 1 else 2
    return columns, (count + columns - 1) // columns


def tile_matrix(index: int, count: int) -> np.ndarray:
    """Clip space of cascade ``index`` -> its tile of the atlas: (u, v, depth) in 0..1."""
    columns, rows = atlas_layout(count)
    column, row = index % columns, index // columns
    m = np.eye(4)
    m[0, 0], m[1, 1], m[2, 2] = 0.5 / columns, 0.5 / rows, 0.5
    m[0, 3] = (column + 0.5) / columns
    m[1, 3] = (row + 0.5) / rows
    m[2, 3] = 0.5
    return m


def tile_rect(index: int, count: int, resolution: int, margin: float) -> tuple[float, ...]:
    """The tile of cascade ``index`` in atlas uv, shrunk by ``margin`` texels: a filter
    kernel clamped to it never reads a neighbouring cascade."""
    columns, rows = atlas_layout(count)
    column, row = index % columns, index // columns
    du, dv = margin / (resolution * columns), margin / (resolution * rows)
    return (
        column / columns + du,
        row / rows + dv,
        (column + 1) / columns - du,
        (row + 1) / rows - dv,
    )
