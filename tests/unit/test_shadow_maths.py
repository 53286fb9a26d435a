"""Cascade maths: the splits cover the view, each slice fits its map, snapping is whole texels."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from engine import math3d
from engine.errors import SceneError
from engine.render.shadow_maths import cascades_for, practical_splits, slice_sphere
from engine.scene import loads_scene


def test_practical_splits_run_from_near_to_the_distance_and_grow():
    splits = practical_splits(1.0, 400.0, 4, 0.75)
    assert splits[0] == 1.0 and splits[-1] == 400.0
    assert np.all(np.diff(splits) > 0)
    even = practical_splits(1.0, 401.0, 4, 0.0)
    assert np.allclose(np.diff(even), 100.0)


def test_the_slice_sphere_holds_the_slice_corners():
    centre, radius = slice_sphere(10.0, 50.0, 0.6, 0.4)
    for z in (10.0, 50.0):
        for sx in (-1, 1):
            for sy in (-1, 1):
                corner = np.array([sx * 0.6 * z, sy * 0.4 * z, z - centre])
                assert np.linalg.norm(corner) <= radius + 1e-9


def corners(view, projection, near, far):
    """World corners of the camera's frustum slice near..far."""
    tan_x, tan_y = 1.0 / projection[0, 0], 1.0 / projection[1, 1]
    inverse = np.linalg.inv(view.astype(np.float64))
    out = []
    for z in (near, far):
        for sx in (-1, 1):
            for sy in (-1, 1):
                out.append(inverse @ np.array([sx * tan_x * z, sy * tan_y * z, -z, 1.0]))
    return np.array(out)


poses = st.tuples(
    st.floats(-500, 500), st.floats(0, 300), st.floats(-500, 500),
    st.floats(-180, 180), st.floats(-80, 80),
)  # fmt: skip
directions = st.tuples(st.floats(-1, 1), st.floats(-1, -0.1), st.floats(-1, 1))


@settings(max_examples=40, deadline=None)
@given(poses, directions, st.integers(1, 4))
def test_every_slice_lies_inside_its_cascade(pose, direction, count):
    x, y, z, yaw, pitch = pose
    view = math3d.view_matrix((x, y, z), yaw, pitch)
    projection = math3d.perspective(50.0, 16 / 9, 0.5, 1000.0)
    cascades = cascades_for(view, projection, np.array(direction), count, 300.0, 0.75, 512, 300.0)
    assert cascades[0].near == pytest.approx(0.5, rel=1e-3)
    assert cascades[-1].far == pytest.approx(300.0, rel=1e-3)
    for first, second in zip(cascades, cascades[1:], strict=False):
        assert first.far == pytest.approx(second.near)
    for cascade in cascades:
        clip = corners(view, projection, cascade.near, cascade.far) @ cascade.matrix.T
        assert np.all(np.abs(clip[:, :3] / clip[:, 3:]) <= 1.0 + 1e-6)


@settings(max_examples=40, deadline=None)
@given(poses, st.floats(-50, 50), st.floats(-50, 50), st.floats(-90, 90))
def test_cascades_move_by_whole_texels_and_keep_their_size_as_the_camera_turns(pose, dx, dz, turn):
    x, y, z, yaw, pitch = pose
    projection = math3d.perspective(50.0, 16 / 9, 0.5, 1000.0)
    direction = np.array([-0.4, -0.8, -0.3])

    def fit(px, pz, yaw_):
        view = math3d.view_matrix((px, y, pz), yaw_, pitch)
        return cascades_for(view, projection, direction, 3, 300.0, 0.75, 1024, 300.0)

    before, after = fit(x, z, yaw), fit(x + dx, z + dz, yaw + turn)
    for a, b in zip(before, after, strict=True):
        assert a.radius == b.radius  # the same size, however the camera turned
        assert np.array_equal(a.view, b.view)
        shift = (a.projection[:2, 3] - b.projection[:2, 3]) / a.projection[0, 0] / a.texel
        assert np.allclose(shift, np.round(shift), atol=1e-3)  # whole texels


@pytest.mark.parametrize(
    "table,field",
    [
        ("sun = { direction = [0.0, 0.0, 0.0] }", "direction"),
        ("sun = { direction = [nan, -1.0, 0.0] }", "direction"),
        ("sun = { shadow_resolution = 0 }", "shadow_resolution"),
        ("sun = { cascades = 5 }", "cascades"),
    ],
)
def test_a_bad_sun_is_one_error_naming_the_field(table, field):
    text = f'[scene]\nname = "s"\nversion = 1\n\n[[entities]]\nname = "sun"\n{table}\n'
    with pytest.raises(SceneError) as caught:
        loads_scene(text)
    message = str(caught.value)
    assert f"sun.{field}" in message, message
