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
        items = [(t, m, mat) for _, (t, m, mat, _w) in frame.world.query(*self.query)]
        if len(items) > 1:
            # Back to front, so nearer translucent surfaces blend over farther ones.
            eye = frame.camera_position
            items.sort(key=lambda item: -float(np.sum((item[0].position - eye) ** 2)))
        for transform, mesh, material in items:
            draw_mesh(frame, transform, mesh, material, frame.lights)
