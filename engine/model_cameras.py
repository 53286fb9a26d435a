"""Keep the cameras a model file places on its nodes where those nodes are.

The model system gives a node that carries a glTF camera a
:class:`~engine.components.Camera`, inactive (``active = True`` from a game chooses it)
and moved by no controller; this system, after the hierarchy is resolved, sets its
position, yaw and pitch from the node's world matrix (glTF cameras look down their
node's -Z with +Y up; a roll the node may have is not kept: the engine's camera has none).
"""

from __future__ import annotations

import math
from typing import Any

import esper
import numpy as np

from engine.components import Camera, ModelPart, Transform
from engine.world import World


def camera_pose(world_rows: np.ndarray) -> tuple[np.ndarray, float, float]:
    """(position, yaw, pitch in degrees) of a camera whose node has this 3x4 matrix."""
    forward = -np.asarray(world_rows[:3, 2], dtype=np.float64)
    forward = forward / max(float(np.linalg.norm(forward)), 1e-12)
    yaw = math.degrees(math.atan2(-forward[0], -forward[2]))
    pitch = math.degrees(math.asin(float(np.clip(forward[1], -1.0, 1.0))))
    return np.asarray(world_rows[:3, 3], dtype=np.float64), yaw, pitch


class ModelCameraSystem(esper.Processor):
    """Place every model part's camera at its node (only when there are any)."""

    def __init__(self, world: World) -> None:
        self.world = world

    def process(self, *args: Any) -> None:
        cameras = self.world.query(Camera, ModelPart, Transform)
        if not cameras:
            return
        store = self.world.transforms
        store.follow(self.world.component_list(Transform))
        store.sync()  # the world matrices as the hierarchy left them this frame
        for _, (camera, _part, transform) in cameras:
            row = store.row_of(transform)
            if row is None:
                continue
            position, yaw, pitch = camera_pose(store.world_rows[row])
            camera.position = position
            camera.yaw = yaw
            camera.pitch = pitch
