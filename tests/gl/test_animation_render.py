"""A still rendered at ``--time T`` shows the model posed at T (headless GL)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from game.still import StillOptions, render_still
from tests.unit.test_animation import bouncing_box

SCENE = """
[scene]
passes = ["lit"]

[[entities]]
name = "camera"
camera = { position = [0.0, 2.0, 14.0], fov = 45.0, near = 0.1, far = 100.0 }

[[entities]]
name = "lamp"
light = { position = [3.0, 8.0, 10.0], radius = 60.0 }

[[entities]]
name = "box"
transform = {}
model = { source = "models/bounce.gltf" }
animation = { clip = "bounce" }
"""


def lit_rows(image) -> np.ndarray:
    pixels = np.asarray(image).astype(int)
    return np.flatnonzero((pixels.sum(axis=2) > 30).any(axis=1))


def test_render_at_a_time_poses_the_model_at_that_time(tmp_path: Path):
    bouncing_box(tmp_path)
    scene = tmp_path / "scene.toml"
    scene.write_text(SCENE)
    tops = {}
    for t in (0.0, 1.0, 2.0):
        image = render_still(StillOptions(size=(96, 96), time=t, scene=scene, asset_roots=[]))
        rows = lit_rows(image)
        assert rows.size, t
        tops[t] = rows.min()
    assert tops[1.0] < tops[0.0] - 10  # 4 units up at the clip's middle key
    assert tops[2.0] == tops[0.0]  # and back down at its end
