"""ReflectiveWaterPass: translucent surfaces that reflect a cube map along reflect()."""

from __future__ import annotations

import numpy as np

from engine.components import Material, Mesh, Transform, Water
from engine.render.binding import draw_mesh
from engine.render.frame import Frame
from engine.render.pass_base import RenderPass


class ReflectiveWaterPass(RenderPass):
    """Draw Water entities after the opaque passes, farthest first, alpha-blended."""

    name = "water"
    after = ("skybox", "terrain")
    query = (Transform, Mesh, Material, Water)
    programs = ("water",)

    def render(self, frame: Frame) -> None:
        items = [
            (float(np.linalg.norm(t.position - frame.camera_position)), t, m, mat)
            for _, (t, m, mat, _w) in frame.world.query(*self.query)
        ]
        # Back to front, so nearer translucent surfaces blend over farther ones.
        items.sort(key=lambda item: -item[0])
        for _, transform, mesh, material in items:
            draw_mesh(frame, transform, mesh, material, frame.lights)
