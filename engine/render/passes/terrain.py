"""LitTerrainPass: per-pixel point lighting of the heightmap, with a bump map."""

from __future__ import annotations

from engine.components import Material, Mesh, Terrain, Transform
from engine.render.binding import draw_mesh, scene_lights
from engine.render.frame import Frame
from engine.render.pass_base import RenderPass


class LitTerrainPass(RenderPass):
    """Draw every Terrain entity opaque, lit by every Light (up to eight)."""

    name = "terrain"
    after = ("skybox",)
    query = (Transform, Mesh, Material, Terrain)
    programs = ("terrain",)

    def render(self, frame: Frame) -> None:
        lights = scene_lights(frame)
        for _, (transform, mesh, material, _tag) in frame.world.query(*self.query):
            draw_mesh(frame, transform.matrix(), mesh, material, lights)
