"""The fly camera: move where you look, turn with the mouse, at a speed set by the wheel;
or walk the terrain (G), with gravity and jumps, the eye at a fixed height above it."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import esper
import numpy as np

from engine import math3d
from engine.components import Camera, FlyCamera
from engine.input import InputState
from engine.terrain_height import Ground, Heightmaps

PITCH_LIMIT = 89.0  # one degree short of straight up/down, where yaw stops meaning anything
WHEEL_STEP = 1.25  # speed factor per wheel notch: a few notches span an order of magnitude
FLY, WALK = "fly", "walk"
MODES = (FLY, WALK)
_UP = np.array([0.0, 1.0, 0.0], np.float32)
GroundAt = Callable[[float, float], "float | None"]  # world (x, z) -> ground height, or None


class FlyCameraController(esper.Processor):
    """Drive each active camera that has a :class:`FlyCamera` from an :class:`InputState`.

    Motion is scaled by the input's real ``dt``, so speed does not depend on frame rate.
    Flying, W/S follow the view direction (pitch included), A/D strafe level, Space/C move
    along world +Y, and the eye stays ``clearance`` above the terrain. Walking, W/A/S/D
    move level, Space jumps, and gravity keeps the eye ``eye_height`` above the ground.
    Off every terrain nothing holds the camera up. Mouse right turns right (yaw
    decreases: positive yaw turns left).

    ``heightmaps`` reads a terrain's heights by file name (``ResourceManager.heightmap``);
    without it there is no ground and the camera flies free.
    """

    def __init__(self, input_state: InputState, heightmaps: Heightmaps | None = None) -> None:
        super().__init__()
        self.input = input_state
        self.ground = Ground(heightmaps) if heightmaps is not None else None

    def process(self, *_args: Any) -> None:  # the clock is ignored: time is input.dt
        state = self.input
        if self.ground is not None:
            self.ground.refresh()
        for _, (camera, fly) in esper.get_components(Camera, FlyCamera):
            if not camera.active or camera.controller == "none":
                continue
            if state.captured and (state.mouse_dx or state.mouse_dy):
                turn(camera, -state.mouse_dx * fly.sensitivity, state.mouse_dy * fly.sensitivity)
            if fly.mode == WALK:
                walk(camera, fly, state, self.ground_height)
            else:
                if state.scroll:
                    fly.speed = float(
                        np.clip(fly.speed * WHEEL_STEP**state.scroll, fly.min_speed, fly.max_speed)
                    )
                fly_step(camera, fly, state, self.ground_height)

    def ground_height(self, x: float, z: float) -> float | None:
        return self.ground.height(x, z) if self.ground is not None else None


def set_mode(fly: FlyCamera, mode: str) -> None:
    """Fly or walk; walking starts with the feet on the ground below (if there is any)."""
    if mode not in MODES:
        raise ValueError(f"camera mode must be one of {', '.join(MODES)}, not {mode!r}")
    fly.mode = mode
    fly.vertical_speed = 0.0
    fly.grounded = mode == WALK  # the next step snaps to the ground, or starts a fall


def toggle_mode(fly: FlyCamera) -> str:
    """Switch between flying and walking; returns the new mode."""
    set_mode(fly, FLY if fly.mode == WALK else WALK)
    return fly.mode


def fly_step(camera: Camera, fly: FlyCamera, state: InputState, ground_at: GroundAt) -> None:
    """Free flight where the keys say, never lower than ``clearance`` above the ground."""
    x, y, z = (float(v) for v in camera.position)
    step = movement(camera, state)
    moved = step is not None
    if step is not None:
        speed = fly.speed * (fly.fast_multiplier if state.is_held("fast") else 1.0)
        distance = speed * state.dt
        x, y, z = x + step[0] * distance, y + step[1] * distance, z + step[2] * distance
    ground = ground_at(x, z)
    if ground is not None and y < ground + fly.clearance:
        y, moved = ground + fly.clearance, True
    if moved:
        camera.position = np.array([x, y, z], np.float32)


def walk(camera: Camera, fly: FlyCamera, state: InputState, ground_at: GroundAt) -> None:
    """One walking step: level motion, then jump, gravity and landing."""
    x, y, z = (float(v) for v in camera.position)
    step = level_movement(camera.yaw, state)
    if step is not None:
        speed = fly.walk_speed * (fly.run_multiplier if state.is_held("fast") else 1.0)
        x, z = x + step[0] * speed * state.dt, z + step[1] * speed * state.dt
    ground = ground_at(x, z)
    if fly.grounded and ground is not None and state.is_held("up"):
        fly.vertical_speed, fly.grounded = fly.jump_speed, False
    if fly.grounded and ground is not None:
        # On the ground the feet follow it, up and down slopes alike.
        y, fly.vertical_speed = ground + fly.eye_height, 0.0
    else:
        fly.grounded = False
        # Exact for constant gravity, so a jump is as high at 20 frames a second as at 144.
        y += fly.vertical_speed * state.dt - 0.5 * fly.gravity * state.dt * state.dt
        fly.vertical_speed -= fly.gravity * state.dt
        if ground is not None and y <= ground + fly.eye_height:
            y, fly.vertical_speed, fly.grounded = ground + fly.eye_height, 0.0, True
    camera.position = np.array([x, y, z], np.float32)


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


def level_movement(yaw: float, state: InputState) -> tuple[float, float] | None:
    """The unit (x, z) direction W/A/S/D ask for on the ground plane, whatever the pitch."""
    held = state.held
    forward = float("forward" in held) - float("back" in held)
    right = float("right" in held) - float("left" in held)
    if not (forward or right):
        return None
    c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
    # forward_vector with pitch 0 is (-sin, 0, -cos); right_vector is (cos, 0, -sin).
    dx = -s * forward + c * right
    dz = -c * forward - s * right
    length = math.hypot(dx, dz)
    return dx / length, dz / length
