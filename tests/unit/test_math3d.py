"""Matrices and conventions: yaw/pitch, view, projection, texture matrix, cube faces."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from engine import math3d
from tests.support.cube_reference import camera_to_world, cube_lookup

angles = st.floats(-360.0, 360.0, allow_nan=False)


def test_default_camera_looks_down_negative_z():
    assert np.allclose(math3d.forward_vector(0.0, 0.0), [0, 0, -1], atol=1e-6)


def test_yaw_turns_left_about_plus_y_and_pitch_looks_up():
    assert np.allclose(math3d.forward_vector(90.0, 0.0), [-1, 0, 0], atol=1e-6)
    assert np.allclose(math3d.forward_vector(0.0, 90.0), [0, 1, 0], atol=1e-6)
    assert np.allclose(math3d.right_vector(90.0), [0, 0, -1], atol=1e-6)


@given(yaw=angles, pitch=st.floats(-89.0, 89.0), pos=st.tuples(*[st.floats(-5e3, 5e3)] * 3))
def test_view_matrix_inverts_the_camera_transform(yaw, pitch, pos):
    view = math3d.view_matrix(pos, yaw, pitch)
    camera = math3d.translation(pos) @ math3d.camera_rotation(yaw, pitch)
    assert np.allclose(view @ camera, np.identity(4), atol=1e-3)
    # The eye sits at the origin of view space, looking down -Z.
    eye = view @ np.array([*pos, 1.0])
    assert np.allclose(eye[:3], 0.0, atol=1e-2)
    ahead = view @ np.array([*(np.array(pos) + 10 * math3d.forward_vector(yaw, pitch)), 1.0])
    assert np.allclose(ahead[:3], [0, 0, -10], atol=1e-2)


@given(yaw=angles, pitch=angles)
def test_camera_rotation_matches_an_independent_formula(yaw, pitch):
    ours = math3d.camera_rotation(yaw, pitch)[:3, :3]
    assert np.allclose(ours, camera_to_world(yaw, pitch), atol=1e-5)


def test_perspective_maps_near_and_far_to_the_depth_range():
    proj = math3d.perspective(45.0, 16 / 9, 1.0, 15000.0)
    near = proj @ np.array([0, 0, -1.0, 1])
    far = proj @ np.array([0, 0, -15000.0, 1])
    assert near[2] / near[3] == pytest.approx(-1.0, abs=1e-5)
    assert far[2] / far[3] == pytest.approx(1.0, abs=1e-4)
    assert proj[1, 1] == pytest.approx(1 / np.tan(np.radians(22.5)), rel=1e-5)
    assert proj[0, 0] == pytest.approx(proj[1, 1] / (16 / 9), rel=1e-5)


def test_gl_bytes_is_column_major():
    m = math3d.translation((1.0, 2.0, 3.0))
    floats = np.frombuffer(math3d.gl_bytes(m), dtype=np.float32)
    assert list(floats[12:15]) == [1.0, 2.0, 3.0]  # GLSL: m[3] is the translation column


def test_rotations_are_counter_clockwise():
    assert np.allclose(math3d.rotation_x(90)[:3, :3] @ [0, 1, 0], [0, 0, 1], atol=1e-6)
    assert np.allclose(math3d.rotation_y(90)[:3, :3] @ [0, 0, 1], [1, 0, 0], atol=1e-6)
    assert np.allclose(math3d.rotation_z(90)[:3, :3] @ [1, 0, 0], [0, 1, 0], atol=1e-6)


def test_texture_matrix_rotates_then_repeats():
    m = math3d.texture_matrix(10.0, 90.0)
    assert np.allclose(m @ [1, 0, 0, 1], [0, 10, 0, 1], atol=1e-5)


def test_cube_face_order_is_gl_order():
    assert math3d.CUBE_FACE_NAMES == ("px", "nx", "py", "ny", "pz", "nz")


@pytest.mark.parametrize("face", range(6))
def test_face_directions_round_trip_through_the_spec_lookup(face):
    size = 16
    directions = math3d.cube_face_directions(face, size)
    found, s, t = cube_lookup(directions)
    centres = (np.arange(size) + 0.5) / size
    assert (found == face).all()
    assert np.allclose(s, centres[None, :]) and np.allclose(t, centres[:, None])


def test_face_orientation_facts_from_the_notes():
    # Top row of +Y points to -Z; top row of -Y points to +Z; side faces are upright.
    assert math3d.cube_face_directions(2, 8)[0, 4][2] < -0.5
    assert math3d.cube_face_directions(3, 8)[0, 4][2] > 0.5
    for face in (0, 1, 4, 5):
        d = math3d.cube_face_directions(face, 8)
        assert d[0, 4][1] > 0.5 and d[-1, 4][1] < -0.5
