"""The colliders debug view: every collider's outline over the picture, in its colour."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from engine.render.collider_lines import SOLID, TRIGGER, box_lines
from game.still import StillOptions, render_still

SCENE = """
[scene]
name = "colliders"
passes = ["skybox", "lit"]
[[entities]]
name = "camera"
camera = { position = [0.0, 0.0, 12.0], controller = "none" }
[[entities]]
name = "sky"
skybox = { cubemap = "cubemaps/sky" }
[[entities]]
name = "crate"
transform = { position = [-3.0, 0.0, 0.0] }
collider = { shape = "box", size = [2.0, 2.0, 2.0] }
[[entities]]
name = "zone"
transform = { position = [3.0, 0.0, 0.0] }
collider = { shape = "sphere", radius = 1.5, trigger = true }
"""


def colour_share(picture: np.ndarray, colour: tuple[float, float, float]) -> np.ndarray:
    want = np.array(colour) * 255
    return np.all(np.abs(picture[..., :3].astype(int) - want) < 40, axis=-1)


def test_boxes_and_triggers_are_outlined_in_their_colours(tmp_path: Path):
    scene = tmp_path / "scene.toml"
    scene.write_text(SCENE, encoding="utf-8")
    options = StillOptions(size=(320, 180), scene=scene, debug_view="colliders")
    picture = np.asarray(render_still(options))
    solid, trigger = colour_share(picture, SOLID), colour_share(picture, TRIGGER)
    assert solid[:, :160].sum() > 100 and solid[:, 160:].sum() == 0  # the box, left
    assert trigger[:, 160:].sum() > 100 and trigger[:, :160].sum() == 0  # the trigger, right
    plain = np.asarray(render_still(StillOptions(size=(320, 180), scene=scene)))
    assert colour_share(plain, SOLID).sum() == 0  # only in the debug view


def test_a_box_outline_is_its_twelve_edges():
    axes = np.array([np.diag([1.0, 2.0, 3.0])])
    ends = box_lines(np.zeros((1, 3)), axes).reshape(12, 2, 3)
    lengths = sorted(float(np.linalg.norm(b - a)) for a, b in ends)
    assert lengths == pytest.approx([2.0] * 4 + [4.0] * 4 + [6.0] * 4)
