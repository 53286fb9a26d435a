"""Ground height under a point: the bilinear sampler against hand-computed values, the
terrain's transform, the edge, and agreement with the mesh the terrain pass draws."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from engine import math3d
from engine.components import Mesh, Terrain, Transform
from engine.errors import ResourceError
from engine.resources import meshes
from engine.resources.images import load_heightmap
from engine.terrain_height import Ground, TerrainSurface, bilinear, heightmap_scale
from engine.world import World
from tests.conftest import ASSETS

# rows = z, columns = x
H = np.array([[0.0, 10.0, 20.0], [4.0, 8.0, 0.0]], dtype=np.float32)


@pytest.mark.parametrize(
    ("col", "row", "expected"),
    [
        (0.0, 0.0, 0.0),  # the samples themselves
        (1.0, 0.0, 10.0),
        (2.0, 1.0, 0.0),
        (0.5, 0.0, 5.0),  # along an edge: linear
        (0.0, 0.5, 2.0),
        (0.5, 0.5, 5.5),  # cell centre: the mean of its four corners (0 + 10 + 4 + 8) / 4
        (1.5, 0.5, 9.5),  # (10 + 20 + 8 + 0) / 4
        (0.25, 0.75, 0.75 * 0.25 * 0 + 0.25 * 0.25 * 10 + 0.75 * 0.75 * 4 + 0.25 * 0.75 * 8),
        (2.0, 0.0, 20.0),  # the far corner belongs to the last cell
    ],
)
def test_bilinear_matches_hand_computed_values(col, row, expected):
    assert float(bilinear(H, col, row)) == pytest.approx(expected)


def test_bilinear_is_vectorised_and_nan_off_the_grid():
    cols = np.array([[0.5, -0.01], [2.01, 1.0]])
    rows = np.array([[0.5, 0.5], [0.0, 1.01]])
    got = bilinear(H, cols, rows)
    assert got.shape == (2, 2)
    assert got[0, 0] == pytest.approx(5.5)
    assert np.isnan(got[0, 1]) and np.isnan(got[1, 0]) and np.isnan(got[1, 1])


def surface(heights=H, cell=16.0, scale=1.25, model=None) -> TerrainSurface:
    found = TerrainSurface.from_terrain(
        heights, cell, scale, np.identity(4) if model is None else model
    )
    assert found is not None
    return found


def test_world_units_follow_the_mesh_layout():
    s = surface()
    # sample (row i, column j) at (16 j, 1.25 h, 16 i)
    assert s.height_at(16.0, 0.0) == pytest.approx(12.5)
    assert s.height_at(8.0, 8.0) == pytest.approx(5.5 * 1.25)
    assert s.height_at(-0.1, 0.0) is None and s.height_at(0.0, 16.1) is None


def test_a_moved_scaled_and_turned_terrain():
    model = (
        math3d.translation((100.0, -20.0, 50.0))
        @ math3d.rotation_y(90.0)
        @ math3d.scale((2.0, 3.0, 2.0))
    )
    s = surface(model=model)
    for j, i in [(0, 0), (1, 0), (2, 1), (0.5, 0.5)]:
        local = np.array([16.0 * j, 0.0, 16.0 * i, 1.0])
        x, _, z, _ = model @ local
        want = float(bilinear(H, j, i)) * 1.25 * 3.0 - 20.0
        assert s.height_at(x, z) == pytest.approx(want, abs=1e-9)
        assert float(s.height(x, z)) == pytest.approx(want, abs=1e-9)


def test_a_tilted_terrain_has_no_ground():
    assert TerrainSurface.from_terrain(H, 16.0, 1.25, math3d.rotation_x(10.0)) is None
    assert TerrainSurface.from_terrain(H, 16.0, 1.25, math3d.scale((1.0, -1.0, 1.0))) is None


@settings(max_examples=200, deadline=None)
@given(
    st.floats(-50.0, 600.0, allow_nan=False),
    st.floats(-50.0, 600.0, allow_nan=False),
    st.integers(0, 2**31 - 1),
)
def test_one_point_and_many_points_agree(x, z, seed):
    heights = np.random.default_rng(seed).uniform(0, 255, (33, 29)).astype(np.float32)
    s = surface(heights)
    many = float(s.height(np.array([x]), np.array([z]))[0])
    one = s.height_at(x, z)
    if one is None:
        assert np.isnan(many)
    else:
        assert one == pytest.approx(many, abs=1e-9)


def test_bilinear_stays_near_the_drawn_triangles():
    """At every vertex the two are equal; inside a cell they differ by at most a quarter of
    the cell's twist |h00 + h11 - h01 - h10|, the bound the camera's clearance covers."""
    heights = load_heightmap(ASSETS / "heightmaps" / "terrain.raw")
    data = meshes.heightmap(heights, 16.0, 1.25)
    s = surface(heights)
    vertices = data.positions[::97]
    np.testing.assert_allclose(s.height(vertices[:, 0], vertices[:, 2]), vertices[:, 1], atol=1e-3)
    h = heights.astype(np.float64) * 1.25
    twist = np.abs(h[:-1, :-1] + h[1:, 1:] - h[:-1, 1:] - h[1:, :-1]) / 4
    # cell centres: the drawn diagonal runs (i, j)-(i+1, j+1), so its midpoint is
    # (h00 + h11) / 2 while bilinear gives the mean of all four
    centre = s.height(
        (np.arange(256)[None, :] + 0.5) * 16.0, (np.arange(256)[:, None] + 0.5) * 16.0
    )
    drawn = (h[:-1, :-1] + h[1:, 1:]) / 2
    np.testing.assert_allclose(np.abs(centre - drawn), twist, atol=1e-6)
    assert twist.max() <= 1.25  # what FlyCamera's clearance and eye height allow for


def test_heightmap_scale_defaults_come_from_the_mesh_builder():
    assert heightmap_scale({}) == (16.0, 1.25)
    assert heightmap_scale({"cell_size": 4.0}) == (4.0, 1.25)


def test_ground_takes_the_highest_terrain_and_follows_changes():
    world = World()
    try:
        low = np.zeros((3, 3), np.float32)
        high = np.full((3, 3), 100.0, np.float32)
        maps = {"low.raw": low, "high.raw": high}
        world.create_entity(Terrain(), Mesh("heightmap", "low.raw"), Transform())
        moved = Transform(position=(1000.0, 0.0, 0.0))
        world.create_entity(Terrain(), Mesh("heightmap", "high.raw"), moved)
        world.create_entity(Mesh("heightmap", "high.raw"), Transform())  # not a Terrain
        ground = Ground(maps.__getitem__)
        world.activate()
        ground.refresh()
        assert ground.height(16.0, 16.0) == 0.0
        assert ground.height(1016.0, 16.0) == pytest.approx(125.0)
        assert ground.height(500.0, 16.0) is None
        moved.position = np.array([0.0, 0.0, 0.0], np.float32)  # now over the low one
        ground.refresh()
        assert ground.height(16.0, 16.0) == pytest.approx(125.0)
    finally:
        world.delete()


def test_an_unreadable_heightmap_is_logged_once_and_gives_no_ground(caplog):
    world = World()
    try:
        world.create_entity(Terrain(), Mesh("heightmap", "gone.raw"), Transform())
        calls = []

        def missing(name: str) -> np.ndarray:
            calls.append(name)
            raise ResourceError(f"asset {name!r} not found")

        ground = Ground(missing)
        world.activate()
        for _ in range(3):
            ground.refresh()
        assert ground.height(0.0, 0.0) is None
        assert calls == ["gone.raw"]  # cached: not retried every frame
        assert [r.getMessage() for r in caplog.records if "gone.raw" in r.getMessage()] == [
            "no ground for the camera from gone.raw: asset 'gone.raw' not found"
        ]
    finally:
        world.delete()


def test_ground_follows_a_reloaded_heightmap_and_keeps_it_when_the_new_one_fails():
    """A heightmap saved while playing: the camera's ground is the new one from the next
    frame; one that no longer loads leaves the last good ground."""
    world = World()
    try:
        maps: dict[str, np.ndarray] = {"hills.raw": np.zeros((3, 3), np.float32)}

        def heightmaps(name: str) -> np.ndarray:
            if name not in maps:
                raise ResourceError(f"{name}: a .raw heightmap must hold N*N bytes")
            return maps[name]

        world.create_entity(Terrain(), Mesh("heightmap", "hills.raw"), Transform())
        ground = Ground(heightmaps)
        world.activate()
        ground.refresh()
        assert ground.height(16.0, 16.0) == 0.0
        maps["hills.raw"] = np.full((5, 5), 8.0, np.float32)  # what a reload swaps in
        ground.refresh()
        assert ground.height(16.0, 16.0) == pytest.approx(10.0)
        del maps["hills.raw"]  # released, and now fails to load
        ground.refresh()
        assert ground.height(16.0, 16.0) == pytest.approx(10.0)
    finally:
        world.delete()
