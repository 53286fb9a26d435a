"""ReflectiveWaterPass: translucent surfaces that reflect a cube map along reflect()."""

from __future__ import annotations

import numpy as np

from engine.components import Material, Mesh, Transform, Water
from engine.render.binding import DrawCall, prepare_draw
from engine.render.frame import Frame
from engine.render.prepared import PreparedPass


class ReflectiveWaterPass(PreparedPass):
    """Draw Water entities after the opaque passes, farthest first, alpha-blended."""

    name = "water"
    after = ("skybox", "terrain")
    query = (Transform, Mesh, Material, Water)
    programs = ("water",)

    def draws(self, frame: Frame) -> list[DrawCall]:
        items = [(t, m, mat) for _, (t, m, mat, _w) in frame.world.query(*self.query)]
        if len(items) > 1:
            # Back to front, so nearer translucent surfaces blend over farther ones.
            eye = frame.camera_position
            items.sort(key=lambda item: -float(np.sum((item[0].position - eye) ** 2)))
        return [prepare_draw(frame, t, m, mat, frame.lights) for t, m, mat in items]
