"""Picking: the ray through a window pixel, through the active camera, and what it hits.

Pixel coordinates are OpenGL's and pyglet's: ``(0, 0)`` is the **bottom-left** pixel of
the window, x grows to the right and y **upwards**, and the ray passes through the
pixel's centre, ``(x + 0.5, y + 0.5)``. So the mouse position pyglet hands to
``on_mouse_press`` can be passed as it is; a row counted from the top of an image (a
PNG from ``render``) is ``y = height - 1 - row``.

The ray is the one the engine draws along: the camera's own ``view()`` and
``projection(width / height)`` (what :func:`engine.render.frame.build_frame` uses),
unprojected in float64 from the near plane to the far plane.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import replace

import numpy as np

from engine.components import Camera
from engine.queries.geometry import GeometrySource
from engine.queries.raycast import Hit, RayMask, raycast_many
from engine.render.frame import active_camera
from engine.world import World


def pixel_rays(
    camera: Camera, x: np.ndarray | float, y: np.ndarray | float, size: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray]:
    """Origins (the camera) and unit directions through pixels ``(x, y)``, as (n, 3) arrays."""
    width, height = size
    xs = np.atleast_1d(np.asarray(x, dtype=np.float64))
    ys = np.atleast_1d(np.asarray(y, dtype=np.float64))
    ndc_x = (xs + 0.5) / width * 2.0 - 1.0
    ndc_y = (ys + 0.5) / height * 2.0 - 1.0
    aspect = width / max(1, height)
    clip_from_world = camera.projection(aspect).astype(np.float64) @ camera.view().astype(
        np.float64
    )
    world_from_clip = np.linalg.inv(clip_from_world)
    count = ndc_x.size
    near = np.stack([ndc_x, ndc_y, -np.ones(count), np.ones(count)], axis=1)
    far = near.copy()
    far[:, 2] = 1.0
    near_w = near @ world_from_clip.T
    far_w = far @ world_from_clip.T
    near_p = near_w[:, :3] / near_w[:, 3:]
    far_p = far_w[:, :3] / far_w[:, 3:]
    directions = far_p - near_p
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    origins = np.broadcast_to(np.asarray(camera.position, dtype=np.float64), (count, 3)).copy()
    return origins, directions


def pixel_ray(camera: Camera, x: float, y: float, size: tuple[int, int]) -> tuple[np.ndarray, ...]:
    """The camera's position and the unit direction through pixel ``(x, y)`` (bottom-left 0)."""
    origins, directions = pixel_rays(camera, x, y, size)
    return origins[0], directions[0]


def pick(
    world: World,
    x: float,
    y: float,
    size: tuple[int, int],
    mask: RayMask = RayMask.SOLID,
    *,
    geometry: GeometrySource | None = None,
    exclude: Collection[int] = (),
) -> Hit | None:
    """What the active camera sees at window pixel ``(x, y)`` of a ``size`` view, or None
    for the sky. ``(0, 0)`` is the bottom-left pixel (pyglet's mouse coordinates).

    Only what lies between the camera's near and far planes counts, as only that is
    drawn; ``distance`` is from the camera's position.
    """
    camera = active_camera(world)
    origins, directions = pixel_rays(camera, x, y, size)
    # The clip planes are distances along the view axis; along this ray they lie farther.
    forward = -camera.view()[2, :3].astype(np.float64)
    stretch = 1.0 / max(float(directions[0] @ forward), 1e-12)
    near, far = camera.near * stretch, camera.far * stretch
    hits = raycast_many(
        world,
        origins + directions * near,  # what is nearer than the near plane is never drawn
        directions,
        far - near,
        mask,
        geometry=geometry,
        exclude=exclude,
    )
    hit = hits.at(0, world)
    return None if hit is None else replace(hit, distance=hit.distance + near)
