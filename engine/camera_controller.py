"""The fly camera: move where you look, turn with the mouse, at a speed set by the wheel."""

from __future__ import annotations

from typing import Any

import esper
import numpy as np

from engine import math3d
from engine.components import Camera, FlyCamera
from engine.input import InputState

PITCH_LIMIT = 89.0  # one degree short of straight up/down, where yaw stops meaning anything
WHEEL_STEP = 1.25  # speed factor per wheel notch: a few notches span an order of magnitude
_UP = np.array([0.0, 1.0, 0.0], np.float32)


class FlyCameraController(esper.Processor):
    """Drive each active camera that has a :class:`FlyCamera` from an :class:`InputState`.

    Motion is scaled by the input's real ``dt``, so speed does not depend on frame rate;
    W/S follow the view direction (pitch included), A/D strafe level, Space/C move along
    world +Y. Mouse right turns right (yaw decreases: positive yaw turns left).
    """

    def __init__(self, input_state: InputState) -> None:
        super().__init__()
        self.input = input_state

    def process(self, *_args: Any) -> None:  # the clock is ignored: time is input.dt
        state = self.input
        for _, (camera, fly) in esper.get_components(Camera, FlyCamera):
            if not camera.active:
                continue
            if state.scroll:
                fly.speed = float(
                    np.clip(fly.speed * WHEEL_STEP**state.scroll, fly.min_speed, fly.max_speed)
                )
            if state.captured and (state.mouse_dx or state.mouse_dy):
                turn(camera, -state.mouse_dx * fly.sensitivity, state.mouse_dy * fly.sensitivity)
            step = movement(camera, state)
            if step is not None:
                speed = fly.speed * (fly.fast_multiplier if state.is_held("fast") else 1.0)
                camera.position = (camera.position + step * (speed * state.dt)).astype(np.float32)


def turn(camera: Camera, yaw_degrees: float, pitch_degrees: float) -> None:
    """Add to yaw (kept within -180..180) and pitch (clamped to +-89 degrees)."""
    camera.yaw = (camera.yaw + yaw_degrees + 180.0) % 360.0 - 180.0
    camera.pitch = float(np.clip(camera.pitch + pitch_degrees, -PITCH_LIMIT, PITCH_LIMIT))


def movement(camera: Camera, state: InputState) -> np.ndarray | None:
    """The unit direction the held keys ask for, or None when they ask for none."""
    held = state.held
    forward = float("forward" in held) - float("back" in held)
    right = float("right" in held) - float("left" in held)
    up = float("up" in held) - float("down" in held)
    if not (forward or right or up):
        return None
    direction = (
        forward * math3d.forward_vector(camera.yaw, camera.pitch)
        + right * math3d.right_vector(camera.yaw)
        + up * _UP
    )
    length = float(np.linalg.norm(direction))
    if length < 1e-6:  # e.g. forward while looking straight up, plus sink: they cancel
        return None
    return (direction / length).astype(np.float32)
