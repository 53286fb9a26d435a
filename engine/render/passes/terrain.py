"""LitTerrainPass: per-pixel point lighting of the heightmap, with a bump map."""

from __future__ import annotations

from engine.components import Material, Mesh, Terrain, Transform
from engine.render.binding import draw_mesh
from engine.render.frame import Frame
from engine.render.pass_base import RenderPass


class LitTerrainPass(RenderPass):
    """Draw every Terrain entity opaque, lit by every Light (up to eight)."""

    name = "terrain"
    after = ("skybox",)
    query = (Transform, Mesh, Material, Terrain)
    programs = ("terrain",)

    def render(self, frame: Frame) -> None:
        for _, (transform, mesh, material, _tag) in frame.world.query(*self.query):
            draw_mesh(frame, transform, mesh, material, frame.lights)
