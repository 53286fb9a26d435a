"""Picking against what is drawn: the depth buffer of a headless frame, unprojected at
each pixel, lies where ``pick`` says the ray through that pixel hits; and the ``pick``
command prints a hit and a sky miss."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator

import numpy as np
import pytest

from engine.components import Material, Terrain
from engine.queries import pick
from engine.render.frame import active_camera
from engine.render.target import OffscreenTarget
from engine.renderer import Renderer
from engine.scene.runtime import build_pipeline
from game.pick import LoadedScene, loaded_scene
from game.still import StillOptions
from tests.conftest import REPO

SIZE = (320, 180)


def tolerance(distance: float, near: float = 1.0) -> float:
    """How far a 24-bit depth sample may lie from the true surface along a pixel's ray.

    One depth step at distance z is about z**2 / (near * 2**24) (0.06 units at 1,000 with
    near = 1, 1 unit at 4,000): allow two steps and a little for float32 vertices."""
    return 0.05 + 2.0 * distance**2 / (near * 2**24)


def drawn_points(loaded: LoadedScene, pixels: np.ndarray) -> np.ndarray:
    """World points the depth buffer holds at ``pixels`` (x, y; bottom-left 0); NaN: sky."""
    for _, terrain in loaded.world.query_component(Terrain):
        terrain.max_pixel_error = 0.0  # full detail: the drawn triangles are the heightmap's
    pipeline = build_pipeline(loaded.scene, loaded.plugins.passes)
    renderer = Renderer(loaded.ctx, loaded.resources, pipeline)
    target = OffscreenTarget(loaded.ctx, SIZE, depth_texture=True)
    try:
        renderer.draw(loaded.world, target.framebuffer, SIZE, 0.0)
        depth = np.frombuffer(target.depth.read(), dtype=np.float32).reshape(SIZE[1], SIZE[0])
    finally:
        target.release()
        renderer.release()
    camera = active_camera(loaded.world)
    inverse = np.linalg.inv(camera.projection(SIZE[0] / SIZE[1]).astype(np.float64) @ camera.view())
    d = depth[pixels[:, 1], pixels[:, 0]].astype(np.float64)  # row 0 is the bottom row in GL
    ndc = np.column_stack(
        [
            (pixels[:, 0] + 0.5) / SIZE[0] * 2 - 1,
            (pixels[:, 1] + 0.5) / SIZE[1] * 2 - 1,
            d * 2 - 1,
            np.ones(len(pixels)),
        ]
    )
    world = ndc @ inverse.T
    points = world[:, :3] / world[:, 3:]
    points[d >= 1.0] = np.nan
    return points


@pytest.fixture
def demo_looking_down() -> Iterator[LoadedScene]:
    options = StillOptions(size=SIZE, camera_changes={"pitch": -20.0})
    with loaded_scene(options) as loaded:
        yield loaded


def grid(columns: int, rows: int) -> np.ndarray:
    xs = np.linspace(5, SIZE[0] - 6, columns).astype(int)
    ys = np.linspace(5, SIZE[1] - 6, rows).astype(int)
    return np.array([(x, y) for y in ys for x in xs])


def test_the_demo_centre_pixel_hits_the_terrain_where_the_depth_buffer_says(demo_looking_down):
    loaded = demo_looking_down
    centre = np.array([[SIZE[0] // 2, SIZE[1] // 2]])
    hit = pick(loaded.world, *centre[0], SIZE, geometry=loaded.resources)
    assert hit is not None and hit.kind == "terrain"
    drawn = drawn_points(loaded, centre)[0]
    assert np.linalg.norm(hit.point - drawn) < tolerance(hit.distance), (hit.point, drawn)


def test_picks_over_the_demo_view_match_its_depth_buffer(demo_looking_down):
    loaded = demo_looking_down
    pixels = grid(9, 7)
    drawn = drawn_points(loaded, pixels)
    for (x, y), point in zip(pixels, drawn, strict=True):
        hit = pick(loaded.world, int(x), int(y), SIZE, geometry=loaded.resources)
        if np.isnan(point[0]):
            assert hit is None, (x, y)
        else:
            assert hit is not None, (x, y)
            assert np.linalg.norm(hit.point - point) < tolerance(hit.distance), (x, y)


def test_picks_over_the_gallery_match_its_depth_buffer_models_included():
    options = StillOptions(size=SIZE, scene=REPO / "game" / "levels" / "gallery.toml")
    with loaded_scene(options) as loaded:
        pixels = grid(16, 9)
        drawn = drawn_points(loaded, pixels)
        nodes, wrong = 0, []
        for (x, y), point in zip(pixels, drawn, strict=True):
            hit = pick(loaded.world, int(x), int(y), SIZE, geometry=loaded.resources)
            material = None if hit is None else loaded.world.try_component(hit.entity, Material)
            if material is not None and not material.depth_write:
                continue  # a translucent globe: drawn, but not into the depth buffer
            if hit is None or np.isnan(point[0]):
                if not (hit is None and np.isnan(point[0])):
                    wrong.append((x, y))
                continue
            nodes += hit.node is not None
            if np.linalg.norm(hit.point - point) >= tolerance(hit.distance):
                wrong.append((x, y))
        assert not wrong
        assert nodes > 0  # some pixels show model parts


def run_pick(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "game", "pick", "--size", "320x180", *args],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_the_pick_command_prints_the_terrain_its_point_and_normal():
    result = run_pick("--at", "160,90", "--pitch", "-20")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[0].startswith("pixel 160,90 of 320x180 (0,0 = bottom-left): terrain")
    point = [float(v) for v in lines[1].split()[1:]]
    normal = [float(v) for v in lines[2].split()[1:]]
    assert 0 < point[0] < 4096 and 0 < point[2] < 4112 and normal[1] > 0.5


def test_the_pick_command_says_when_the_pixel_is_sky():
    result = run_pick("--at", "160,170", "--pitch", "30")
    assert result.returncode == 0, result.stderr
    assert "sky" in result.stdout and "point" not in result.stdout


def test_a_pixel_outside_the_view_is_one_error_line():
    result = run_pick("--at", "320,10")
    assert result.returncode == 1
    assert result.stderr.strip().startswith("error: --at 320,10 lies outside the 320x180")
