"""The fly camera, driven through an InputState and a real esper world (no window, no GL)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from engine import math3d
from engine.camera_controller import PITCH_LIMIT, WHEEL_STEP, FlyCameraController
from engine.clock import SceneClock
from engine.components import Camera, FlyCamera
from engine.input import InputState
from engine.world import World


@pytest.fixture
def rig():
    world = World()
    state = InputState(captured=True)
    camera = Camera(position=(100.0, 50.0, 200.0))
    fly = FlyCamera(speed=400.0)
    world.create_entity(camera, fly)
    world.add_processor(FlyCameraController(state))
    yield world, state, camera, fly
    world.delete()


def frame(world: World, state: InputState, dt: float, clock: SceneClock | None = None) -> None:
    """What the app does each frame: set dt, run the systems, drop per-frame deltas."""
    state.begin_frame(dt)
    world.process(clock or SceneClock())
    state.end_frame()


def test_forward_moves_speed_times_dt_along_the_view(rig):
    world, state, camera, fly = rig
    start = camera.position.copy()
    state.press("forward")
    frame(world, state, 0.5)
    step = camera.position - start
    assert np.linalg.norm(step) == pytest.approx(fly.speed * 0.5, rel=1e-5)
    np.testing.assert_allclose(step / np.linalg.norm(step), [0.0, 0.0, -1.0], atol=1e-6)


def test_motion_does_not_depend_on_frame_rate(rig):
    world, state, camera, _ = rig
    start = camera.position.copy()
    state.press("forward")
    state.press("right")
    for _ in range(60):
        frame(world, state, 1.0 / 60.0)
    many_small = camera.position - start
    camera.position = start.copy()
    frame(world, state, 1.0)
    np.testing.assert_allclose(many_small, camera.position - start, rtol=1e-4)


def test_motion_continues_while_scene_time_is_paused(rig):
    world, state, camera, _ = rig
    start = camera.position.copy()
    state.press("back")
    frame(world, state, 0.25, SceneClock(paused=True))
    assert camera.position[2] > start[2]  # back is +Z at yaw 0


def test_shift_multiplies_the_speed(rig):
    world, state, camera, fly = rig
    start = camera.position.copy()
    state.press("forward")
    state.press("fast")
    frame(world, state, 0.1)
    moved = float(np.linalg.norm(camera.position - start))
    assert moved == pytest.approx(fly.speed * fly.fast_multiplier * 0.1, rel=1e-5)


def test_space_and_c_move_along_world_up_whatever_the_pitch(rig):
    world, state, camera, fly = rig
    camera.pitch = -60.0
    start = camera.position.copy()
    state.press("up")
    frame(world, state, 0.1)
    np.testing.assert_allclose(camera.position - start, [0.0, fly.speed * 0.1, 0.0], atol=1e-3)
    state.release("up")
    state.press("down")
    frame(world, state, 0.1)
    np.testing.assert_allclose(camera.position, start, atol=1e-3)


def test_mouse_right_turns_right_and_up_looks_up(rig):
    world, state, camera, fly = rig
    before = math3d.forward_vector(camera.yaw, camera.pitch)
    state.move_mouse(100.0, 40.0)
    frame(world, state, 0.016)
    assert camera.yaw == pytest.approx(-100.0 * fly.sensitivity)
    assert camera.pitch == pytest.approx(40.0 * fly.sensitivity)
    after = math3d.forward_vector(camera.yaw, camera.pitch)
    right = math3d.right_vector(0.0)
    assert float(np.dot(after - before, right)) > 0.0  # the view swung towards +X (right)


def test_mouse_is_ignored_until_captured(rig):
    world, state, camera, _ = rig
    state.captured = False
    state.move_mouse(500.0, 500.0)
    frame(world, state, 0.016)
    assert (camera.yaw, camera.pitch) == (0.0, 0.0)


def test_pitch_is_clamped_to_89_degrees(rig):
    world, state, camera, _ = rig
    state.move_mouse(0.0, 10_000.0)
    frame(world, state, 0.016)
    assert camera.pitch == PITCH_LIMIT
    state.move_mouse(0.0, -50_000.0)
    frame(world, state, 0.016)
    assert camera.pitch == -PITCH_LIMIT


def test_yaw_stays_within_a_turn(rig):
    world, state, camera, _ = rig
    for _ in range(20):
        state.move_mouse(-1000.0, 0.0)
        frame(world, state, 0.016)
    assert -180.0 <= camera.yaw < 180.0
    assert camera.yaw == pytest.approx((20 * 150.0 + 180.0) % 360.0 - 180.0)


def test_the_wheel_scales_speed_within_its_limits(rig):
    world, state, _, fly = rig
    state.turn_wheel(2)
    frame(world, state, 0.016)
    assert fly.speed == pytest.approx(400.0 * WHEEL_STEP**2)
    state.turn_wheel(-100)
    frame(world, state, 0.016)
    assert fly.speed == fly.min_speed
    state.turn_wheel(100)
    frame(world, state, 0.016)
    assert fly.speed == fly.max_speed


def test_only_active_cameras_with_a_fly_component_move(rig):
    world, state, camera, _ = rig
    idle = Camera(position=(0.0, 0.0, 0.0), active=False)
    plain = Camera(position=(5.0, 5.0, 5.0))
    world.create_entity(idle, FlyCamera())
    world.create_entity(plain)
    state.press("forward")
    frame(world, state, 1.0)
    np.testing.assert_array_equal(idle.position, [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(plain.position, [5.0, 5.0, 5.0])


def test_deltas_are_dropped_after_each_frame(rig):
    world, state, camera, _ = rig
    state.move_mouse(10.0, 0.0)
    frame(world, state, 0.016)
    yaw = camera.yaw
    frame(world, state, 0.016)
    assert camera.yaw == yaw
    assert (state.mouse_dx, state.mouse_dy, state.scroll) == (0.0, 0.0, 0.0)


@settings(max_examples=60, deadline=None)
@given(
    yaw=st.floats(-180.0, 180.0),
    pitch=st.floats(-89.0, 89.0),
    dt=st.floats(0.001, 0.25),
)
def test_forward_follows_any_view_direction(yaw: float, pitch: float, dt: float):
    world = World()
    try:
        state = InputState(held={"forward"})
        camera = Camera(position=(0.0, 0.0, 0.0), yaw=yaw, pitch=pitch)
        world.create_entity(camera, FlyCamera(speed=100.0))
        world.add_processor(FlyCameraController(state))
        frame(world, state, dt)
        expected = math3d.forward_vector(yaw, pitch) * 100.0 * dt
        np.testing.assert_allclose(camera.position, expected, atol=1e-3)
    finally:
        world.delete()
