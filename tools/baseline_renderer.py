"""A hand-written raw-moderngl renderer of the demo scene: the benchmark's baseline.

No entities, no resource manager, no passes: every GL object made up front and every
uniform written directly, as one would write the tutorial by hand. It uses the same GLSL
files, textures and geometry, so the engine's overhead is the difference in frame time.
"""

from __future__ import annotations

import re
from pathlib import Path

import moderngl
import numpy as np
from PIL import Image

from engine import math3d
from engine.resources import meshes
from engine.resources.manager import default_anisotropy
from game import demo, paths

_INCLUDE = re.compile(r'^\s*#include\s+"([^"]+)"\s*$', re.M)


def _source(path: Path) -> str:
    return _INCLUDE.sub(lambda m: _source(paths.SHADERS / m.group(1)), path.read_text())


def _program(ctx: moderngl.Context, name: str) -> moderngl.Program:
    return ctx.program(
        vertex_shader=_source(paths.SHADERS / f"{name}.vert"),
        fragment_shader=_source(paths.SHADERS / f"{name}.frag"),
    )


def _texture(ctx: moderngl.Context, name: str) -> moderngl.Texture:
    """A mipmapped texture, filtered as the engine filters it on this renderer."""
    image = Image.open(paths.ASSETS / name)
    mode = "RGBA" if image.mode == "RGBA" else "RGB"
    pixels = np.flipud(np.asarray(image.convert(mode)))
    tex = ctx.texture((pixels.shape[1], pixels.shape[0]), pixels.shape[2], pixels.tobytes())
    tex.build_mipmaps()
    tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
    tex.anisotropy = default_anisotropy(ctx)
    return tex


class BaselineRenderer:
    """Draw sky, terrain and water with direct moderngl calls."""

    def __init__(self, ctx: moderngl.Context, camera: demo.CameraStart) -> None:
        self.ctx = ctx
        self.camera = camera
        self.sky_prog = _program(ctx, "skybox")
        self.terrain_prog = _program(ctx, "terrain")
        self.water_prog = _program(ctx, "water")
        faces = [
            np.asarray(Image.open(paths.ASSETS / f"{demo.SKY}/{n}.png").convert("RGB"))
            for n in math3d.CUBE_FACE_NAMES
        ]
        size = faces[0].shape[0]
        self.cube = ctx.texture_cube((size, size), 3, b"".join(f.tobytes() for f in faces))
        self.cube.build_mipmaps()
        self.cube.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
        self.rock = _texture(ctx, "textures/rock.png")
        self.rock_n = _texture(ctx, "textures/rock_normal.png")
        self.water = _texture(ctx, "textures/water.png")
        self.water_n = _texture(ctx, "textures/water_normal.png")
        heights = np.frombuffer((paths.ASSETS / demo.HEIGHTMAP).read_bytes(), np.uint8)
        terrain = meshes.heightmap(heights.reshape(257, 257).astype(np.float32))
        quad = meshes.quad()
        fmt = "3f 3f 4f 2f 4f"
        names = ["in_position", "in_normal", "in_tangent", "in_texcoord", "in_colour"]
        self.buffers = [
            ctx.buffer(terrain.interleaved().tobytes()),
            ctx.buffer(terrain.indices.tobytes()),
            ctx.buffer(quad.interleaved().tobytes()),
        ]
        self.terrain_vao = ctx.vertex_array(
            self.terrain_prog, [(self.buffers[0], fmt, *names)], self.buffers[1], 4
        )
        self.water_vao = ctx.vertex_array(self.water_prog, [(self.buffers[2], fmt, *names)])
        self.sky_vao = ctx.vertex_array(self.sky_prog, [(self.buffers[2], "3f 52x", "in_position")])
        half = demo.EXTENT / 2.0
        self.water_model = (
            math3d.translation((half, demo.WATER_LEVEL, half))
            @ math3d.rotation_x(90.0)
            @ math3d.scale((half, half, 1.0))
        )
        self._lights(self.terrain_prog)
        self._lights(self.water_prog)
        self.terrain_prog["u_ambient"].value = (0.12, 0.12, 0.14)
        self.terrain_prog["u_shininess"].value = 33.0
        self.terrain_prog["u_specular"].value = 0.33
        self.terrain_prog["u_model"].write(math3d.gl_bytes(np.identity(4)))
        self.terrain_prog["u_normal_matrix"].write(math3d.gl_bytes(np.identity(3)))
        self.terrain_prog["u_texture_matrix"].write(math3d.gl_bytes(np.identity(4)))
        self.terrain_prog["u_diffuse"].value = 0
        self.terrain_prog["u_bump"].value = 1
        water = self.water_prog
        for name, value in (
            ("u_ambient", (0.25, 0.25, 0.3)),
            ("u_shininess", 60.0),
            ("u_specular", 0.6),
            ("u_reflectivity", 0.6),
            ("u_bumpiness", 0.35),
            ("u_diffuse", 0),
            ("u_bump", 1),
            ("u_cube", 2),
        ):
            water[name].value = value
        water["u_model"].write(math3d.gl_bytes(self.water_model))
        normal = np.linalg.inv(self.water_model[:3, :3]).T
        water["u_normal_matrix"].write(math3d.gl_bytes(normal))
        self.sky_prog["u_cube"].value = 0

    def _lights(self, prog: moderngl.Program) -> None:
        half = demo.EXTENT / 2.0
        prog["u_light_count"].value = 1
        for name, first in (
            ("u_light_pos", (half, 500.0, half)),
            ("u_light_colour", (0.9, 0.9, 1.0, 1.0)),
            ("u_light_radius", (half,)),
        ):
            array = np.zeros((prog[name].array_length, len(first)), np.float32)
            array[0] = first
            prog[name].write(array.tobytes())

    def draw(self, fbo: moderngl.Framebuffer, size: tuple[int, int], time: float) -> None:
        ctx, cam = self.ctx, self.camera
        view = math3d.gl_bytes(math3d.view_matrix(cam.position, cam.yaw, cam.pitch))
        proj = math3d.gl_bytes(math3d.perspective(cam.fov, size[0] / size[1], 1.0, 15000.0))
        fbo.use()
        fbo.depth_mask = True
        fbo.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
        ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND)
        fbo.depth_mask = False
        self.sky_prog["u_view"].write(view)
        self.sky_prog["u_projection"].write(proj)
        self.cube.use(0)
        self.sky_vao.render(moderngl.TRIANGLE_STRIP)
        fbo.depth_mask = True
        ctx.enable(moderngl.DEPTH_TEST)
        t = self.terrain_prog
        t["u_view"].write(view)
        t["u_projection"].write(proj)
        t["u_camera_pos"].value = tuple(cam.position)
        self.rock.use(0)
        self.rock_n.use(1)
        self.terrain_vao.render(moderngl.TRIANGLES)
        w = self.water_prog
        w["u_view"].write(view)
        w["u_projection"].write(proj)
        w["u_camera_pos"].value = tuple(cam.position)
        w["u_texture_matrix"].write(math3d.gl_bytes(math3d.texture_matrix(10.0, time)))
        self.water.use(0)
        self.water_n.use(1)
        self.cube.use(2)
        ctx.enable(moderngl.BLEND)
        ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
        fbo.depth_mask = False
        self.water_vao.render(moderngl.TRIANGLE_STRIP)
        fbo.depth_mask = True

    def release(self) -> None:
        for obj in (self.terrain_vao, self.water_vao, self.sky_vao, *self.buffers):
            obj.release()
        for obj in (self.cube, self.rock, self.rock_n, self.water, self.water_n):
            obj.release()
        for prog in (self.sky_prog, self.terrain_prog, self.water_prog):
            prog.release()
