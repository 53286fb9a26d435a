"""SkyboxPass: the background, one full-screen quad sampling the sky cube map."""

from __future__ import annotations

import moderngl

from engine.components import Mesh, Skybox
from engine.render.binding import apply_frame, set_uniform
from engine.render.frame import Frame
from engine.render.pass_base import RenderPass


class SkyboxPass(RenderPass):
    """Draw the sky first, behind everything, with depth test and depth writes off.

    The vertex shader turns each quad corner into a view-space direction through the
    inverse projection diagonal, then rotates it into the world by the camera rotation
    (the transposed view rotation), so the sky follows camera turns and field of view.
    """

    name = "skybox"
    before = ("terrain", "water")
    query = (Skybox,)
    programs = ("skybox",)

    def __init__(self) -> None:
        super().__init__()
        self._quad = Mesh("quad")

    def render(self, frame: Frame) -> None:
        skyboxes = list(frame.world.query_component(Skybox))
        if not skyboxes:
            return
        _, skybox = skyboxes[0]
        resources = frame.resources
        program = resources.program("skybox")
        apply_frame(program, frame)
        set_uniform(program, "u_sky_rotation", float(skybox.rotation))
        resources.cubemap(skybox.cubemap).use(0)
        set_uniform(program, "u_cube", 0)
        # The sky is infinitely far: it must neither hide nor be hidden by depth.
        frame.ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND)
        frame.target.depth_mask = False
        resources.vertex_array(self._quad, "skybox").render()
        frame.target.depth_mask = True
        frame.ctx.enable(moderngl.DEPTH_TEST)
