"""The follow rig: a camera that trails an entity, as a third-person game's does.

Runs in the late update, after the game moved its player, so the frame shows the player
where it now is. The eye goes to the target's position plus the offset (turned with the
target's yaw), eased there exponentially (frame-rate independent), kept ``clearance``
above the terrain, and aimed at the target.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import esper
import numpy as np

from engine.components import Camera, Follow, Transform
from engine.terrain_height import Ground
from engine.world import World

if TYPE_CHECKING:
    from engine.resources.manager import ResourceManager


class FollowCameraSystem(esper.Processor):
    """Move every camera with a :class:`Follow` to trail its target entity."""

    def __init__(self, world: World, resources: Callable[[], ResourceManager] | None = None):
        super().__init__()
        self.world = world
        self.ground = (
            Ground(lambda name: resources().heightmap(name)) if resources is not None else None
        )
        self._snapped: set[int] = set()  # rigs placed once already: later frames ease

    def process(self, ctx: Any = None) -> None:
        rigs = self.world.query(Camera, Follow)
        if not rigs:
            return
        if self.ground is not None:
            self.ground.refresh()
        dt = float(getattr(ctx, "dt", 0.0) or 0.0)
        for entity, (camera, follow) in rigs:
            target = self._target(follow.target)
            if target is None:
                continue
            first = entity not in self._snapped
            self._snapped.add(entity)
            place(camera, follow, target, 0.0 if first else dt, self._ground_height)

    def _target(self, name: str) -> Transform | None:
        entity = self.world.entity_named(name)
        return None if entity is None else self.world.try_component(entity, Transform)

    def _ground_height(self, x: float, z: float) -> float | None:
        return self.ground.height(x, z) if self.ground is not None else None


def place(
    camera: Camera,
    follow: Follow,
    target: Transform,
    dt: float,
    ground_at: Callable[[float, float], float | None],
) -> None:
    """One step of the rig; ``dt`` 0 snaps the eye to where it is going."""
    origin = np.asarray(target.position, np.float64)
    offset = np.asarray(follow.offset, np.float64)
    if not follow.world_offset:
        yaw = math.radians(float(target.rotation[1]))
        c, s = math.cos(yaw), math.sin(yaw)
        offset = np.array(
            [c * offset[0] + s * offset[2], offset[1], -s * offset[0] + c * offset[2]]
        )
    goal = origin + offset
    eye = goal
    if follow.smoothing > 0.0 and dt > 0.0:
        keep = math.exp(-dt / follow.smoothing)
        eye = goal + (np.asarray(camera.position, np.float64) - goal) * keep
    ground = ground_at(float(eye[0]), float(eye[2]))
    if ground is not None and eye[1] < ground + follow.clearance:
        eye[1] = ground + follow.clearance
    camera.position = eye
    look = origin + np.array([0.0, follow.look_height, 0.0]) - eye
    flat = math.hypot(look[0], look[2])
    if flat > 1e-9 or abs(look[1]) > 1e-9:
        camera.yaw = math.degrees(math.atan2(-look[0], -look[2]))
        camera.pitch = max(-89.0, min(89.0, math.degrees(math.atan2(look[1], flat))))
