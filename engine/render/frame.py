"""The per-frame context every pass receives."""

from __future__ import annotations

from dataclasses import dataclass, field

import moderngl
import numpy as np

from engine.components import Camera, Light
from engine.errors import TarnError
from engine.resources.manager import ResourceManager
from engine.world import World


@dataclass
class Frame:
    """What a pass needs to draw one frame: matrices, camera, time, viewport and target."""

    ctx: moderngl.Context
    resources: ResourceManager
    world: World
    view: np.ndarray
    projection: np.ndarray
    camera_position: np.ndarray
    time: float
    viewport: tuple[int, int]
    target: moderngl.Framebuffer
    lights: list[Light] = field(default_factory=list)  # gathered once, read by every pass

    @property
    def aspect(self) -> float:
        return self.viewport[0] / max(1, self.viewport[1])


def active_camera(world: World) -> Camera:
    """The first camera marked active; a scene without one is an error."""
    for _, camera in world.query_component(Camera):
        if camera.active:
            return camera
    raise TarnError("the scene has no active Camera entity")


def build_frame(
    world: World,
    ctx: moderngl.Context,
    resources: ResourceManager,
    target: moderngl.Framebuffer,
    viewport: tuple[int, int],
    time: float,
) -> Frame:
    camera = active_camera(world)
    aspect = viewport[0] / max(1, viewport[1])
    return Frame(
        ctx=ctx,
        resources=resources,
        world=world,
        view=camera.view(),
        projection=camera.projection(aspect),
        camera_position=camera.position.copy(),
        time=time,
        viewport=viewport,
        target=target,
        lights=[light for _, light in world.query_component(Light)],
    )
