"""Image-based light: a cube map baked on the GPU into what physically based shading reads.

- a diffuse irradiance cube (``IRRADIANCE_SIZE`` a side, the cosine-weighted hemisphere),
- a prefiltered specular cube whose mip levels hold the radiance GGX lobes of rising
  roughness bring (``PREFILTER_SIZE`` at roughness 0, ``SAMPLES`` importance samples),
- the split-sum BRDF table (``LUT_SIZE`` square), made once per context.

Each face (and level) is drawn into a half-float 2D target and copied into the cube on
the GPU with ``glCopyTexSubImage2D`` (moderngl cannot attach a cube face to a
framebuffer, its issue 266). The sizes are small because llvmpipe shades on the CPU:
tools/bench_models.py measures a 512² sky's bake. The resource manager owns the results
(:meth:`ResourceManager.environment`): baked on first use, again when the cube map is
reloaded or a probe redraws it, released with the manager.
"""

from __future__ import annotations

import ctypes
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

import moderngl

from engine.resources.gl_functions import gl_functions

log = logging.getLogger(__name__)

IRRADIANCE_SIZE = 32
IRRADIANCE_SOURCE = 16  # texels a side of the source level the irradiance integral reads
PREFILTER_SIZE = 128
ROUGHNESS_LEVELS = 6  # levels 0..5 hold roughness 0, 0.2, ..., 1 (smaller ones roughness 1)
SAMPLES = 64
LUT_SIZE = 64
LUT_BYTES = LUT_SIZE * LUT_SIZE * 4  # two half floats a texel
BAKE_UNIT = 0  # the source cube's unit while a bake draws
GL_TEXTURE_CUBE_MAP_POSITIVE_X = 0x8515
BAKE_PROGRAMS = ("ibl_irradiance", "ibl_prefilter")
_SIGNATURES = {"glCopyTexSubImage2D": (None, ctypes.c_uint, *[ctypes.c_int] * 7)}


@dataclass
class EnvironmentMaps:
    """One environment's baked light; ``lods`` is the prefiltered level of roughness 1."""

    irradiance: moderngl.TextureCube
    prefiltered: moderngl.TextureCube
    lods: float
    programs: tuple[int, ...] = ()  # the bake programs' generations it was baked with

    @property
    def nbytes(self) -> int:
        """Half-float RGBA texels, the prefiltered chain counted as 4/3 of its level 0."""
        irradiance = 6 * self.irradiance.size[0] ** 2 * 8
        return irradiance + 6 * self.prefiltered.size[0] ** 2 * 8 * 4 // 3

    def release(self) -> None:
        self.irradiance.release()
        self.prefiltered.release()


class IblBaker:
    """Draws the bakes; ``program`` gives the manager's current program by name."""

    def __init__(self, ctx: moderngl.Context, program: Callable[[str], moderngl.Program]) -> None:
        self.ctx = ctx
        self._program = program
        self._copy = (gl_functions(ctx, _SIGNATURES) or {}).get("glCopyTexSubImage2D")
        self._targets: dict[int, tuple[moderngl.Texture, moderngl.Framebuffer]] = {}
        self._kept: list[moderngl.Framebuffer] = []
        self.prefilter_size = PREFILTER_SIZE
        self.samples = SAMPLES

    def brdf_lut(self) -> moderngl.Texture:
        """The split-sum table: n.v across, roughness up; red the scale, green the bias."""
        lut = self.ctx.texture((LUT_SIZE, LUT_SIZE), 2, dtype="f2")
        lut.repeat_x = lut.repeat_y = False  # an edge texel, not the opposite one
        # Kept until the baker goes: moderngl binds the framebuffer it last bound again
        # after making a new one, and a deleted one is GL_INVALID_OPERATION there.
        framebuffer = self.ctx.framebuffer(color_attachments=[lut])
        self._kept.append(framebuffer)
        self._draw(framebuffer, LUT_SIZE, self._program("ibl_brdf"), {})
        return lut

    def bake(
        self, source: moderngl.TextureCube, srgb: bool, into: EnvironmentMaps | None = None
    ) -> EnvironmentMaps:
        """The irradiance and prefiltered cubes of ``source`` (mipmapped: samples read its
        smaller levels); ``srgb`` says its texels are sRGB-encoded 8-bit values. ``into``
        bakes into existing cubes (a probe's update) instead of making new ones."""
        size = source.size[0]
        maps = into if into is not None else self.new_maps()
        irradiance, prefiltered = maps.irradiance, maps.prefiltered
        lod = max(math.log2(max(size, 1) / IRRADIANCE_SOURCE), 0.0)
        self._faces(
            source, irradiance, 0, IRRADIANCE_SIZE, "ibl_irradiance",
            {"u_source": BAKE_UNIT, "u_source_lod": lod, "u_source_srgb": srgb},
        )  # fmt: skip
        levels = int(math.log2(self.prefilter_size)) + 1
        for level in range(levels):
            roughness = min(level / (ROUGHNESS_LEVELS - 1), 1.0)
            uniforms: dict[str, object] = {
                "u_source": BAKE_UNIT,
                "u_roughness": roughness,
                "u_source_size": float(size),
                "u_samples": self.samples,
                "u_source_srgb": srgb,
            }
            self._faces(
                source, prefiltered, level, self.prefilter_size >> level, "ibl_prefilter", uniforms
            )
        return maps

    def new_maps(self) -> EnvironmentMaps:
        irradiance = self.ctx.texture_cube((IRRADIANCE_SIZE,) * 2, 4, dtype="f2")
        irradiance.filter = (moderngl.LINEAR, moderngl.LINEAR)
        prefiltered = self.ctx.texture_cube((self.prefilter_size,) * 2, 4, dtype="f2")
        prefiltered.build_mipmaps()  # allocates the chain that the bake fills
        prefiltered.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
        return EnvironmentMaps(irradiance, prefiltered, float(ROUGHNESS_LEVELS - 1))

    def _faces(
        self,
        source: moderngl.TextureCube,
        cube: moderngl.TextureCube,
        level: int,
        size: int,
        program_name: str,
        uniforms: dict[str, object],
    ) -> None:
        program = self._program(program_name)
        texture, framebuffer = self._target(size)
        for face in range(6):
            source.use(BAKE_UNIT)  # after the target is made: making a texture binds it
            self._draw(framebuffer, size, program, {**uniforms, "u_face": face})
            self._store(framebuffer, texture, cube, face, level, size)

    def _store(
        self,
        framebuffer: moderngl.Framebuffer,
        texture: moderngl.Texture,
        cube: moderngl.TextureCube,
        face: int,
        level: int,
        size: int,
    ) -> None:
        if self._copy is not None:
            framebuffer.use()  # the read framebuffer of the copy
            cube.use(BAKE_UNIT + 1)  # bound through moderngl, so it knows the binding
            self._copy(GL_TEXTURE_CUBE_MAP_POSITIVE_X + face, level, 0, 0, 0, 0, size, size)
        elif level == 0:
            # moderngl writes level 0 of a cube only: the chain keeps what it was allocated
            # with, so the material's roughness shows as level 0's (logged once per bake).
            cube.write(face, texture.read())
        if face == 5 and level == 1 and self._copy is None:
            log.warning("raw GL unavailable: prefiltered environment has level 0 only")

    def _target(self, size: int) -> tuple[moderngl.Texture, moderngl.Framebuffer]:
        made = self._targets.get(size)
        if made is None:
            texture = self.ctx.texture((size, size), 4, dtype="f2")
            made = self._targets[size] = (
                texture,
                self.ctx.framebuffer(color_attachments=[texture]),
            )
        return made

    def _draw(
        self,
        framebuffer: moderngl.Framebuffer,
        size: int,
        program: moderngl.Program,
        uniforms: dict[str, object],
    ) -> None:
        framebuffer.use()
        framebuffer.viewport = (0, 0, size, size)
        for name, value in uniforms.items():
            member = program.get(name, None)
            if isinstance(member, moderngl.Uniform):
                member.value = value
        # No depth, no blending, no culling: every texel of the target is written once.
        self.ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND | moderngl.CULL_FACE)
        vao = self.ctx.vertex_array(program, [])  # no attributes: made from gl_VertexID
        try:
            vao.render(moderngl.TRIANGLES, vertices=3)
        finally:
            vao.release()

    def release(self) -> None:
        for texture, framebuffer in self._targets.values():
            framebuffer.release()
            texture.release()
        self._targets.clear()
        for framebuffer in self._kept:
            framebuffer.release()
        self._kept.clear()
