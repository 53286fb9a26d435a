"""The two GL copies moderngl 5.13 does not offer, called through the system's GL library.

- A depth-only or colour-only ``glBlitFramebuffer``: ``ctx.copy_framebuffer`` always blits
  colour and depth together, which costs a multisampled frame a second full resolve
  where only its depth is wanted (soft shores read the opaque scene's depth).
- ``glCopyTexSubImage2D`` into a cube-map face: moderngl cannot attach a ``TextureCube``
  face to a framebuffer (its issue 266), so a probe renders each face into a 2D target and
  copies it into the face on the GPU, with no read-back.

The functions come from glcontext's loader, the one moderngl resolved its own with
(:func:`engine.resources.gl_functions.gl_functions`), so they reach the context current on
this thread, EGL or GLX alike. Where it cannot give them (:func:`load_raw_gl` returns None)
callers fall back to moderngl: a colour+depth ``copy_framebuffer``, and a copy through a
pixel buffer that stays on the GPU.
"""

from __future__ import annotations

import ctypes
import logging
from typing import Any

import moderngl

from engine.resources.gl_functions import gl_functions

log = logging.getLogger(__name__)

GL_READ_FRAMEBUFFER = 0x8CA8
GL_DEPTH_BUFFER_BIT = 0x00000100
GL_COLOR_BUFFER_BIT = 0x00004000
GL_NEAREST = 0x2600
GL_TEXTURE_CUBE_MAP_POSITIVE_X = 0x8515
_SIGNATURES: dict[str, tuple[Any, ...]] = {
    "glBindFramebuffer": (None, ctypes.c_uint, ctypes.c_uint),
    "glBlitFramebuffer": (None, *[ctypes.c_int] * 8, ctypes.c_uint, ctypes.c_uint),
    "glCopyTexSubImage2D": (None, ctypes.c_uint, *[ctypes.c_int] * 7),
}


class RawGL:
    """The few raw GL entry points the engine calls; moderngl binds everything else."""

    def __init__(self, functions: dict[str, Any]) -> None:
        self._bind = functions["glBindFramebuffer"]
        self._blit = functions["glBlitFramebuffer"]
        self._copy = functions["glCopyTexSubImage2D"]

    def blit(
        self,
        source: moderngl.Framebuffer,
        destination: moderngl.Framebuffer,
        size: tuple[int, int],
        depth: bool,
    ) -> None:
        """Copy (and resolve, from a multisampled source) the colour or the depth only.

        Leaves ``destination`` bound for reading and drawing; the caller binds its own
        framebuffer again with ``use()``.
        """
        destination.use()  # binds it for reading and drawing, through moderngl
        self._bind(GL_READ_FRAMEBUFFER, source.glo)
        width, height = size
        mask = GL_DEPTH_BUFFER_BIT if depth else GL_COLOR_BUFFER_BIT
        self._blit(0, 0, width, height, 0, 0, width, height, mask, GL_NEAREST)
        destination.use()

    def blit_depth_region(
        self,
        source: moderngl.Framebuffer,
        destination: moderngl.Framebuffer,
        rect: tuple[int, int, int, int],
    ) -> None:
        """Copy the depth of one ``(x, y, width, height)`` region between same-sized targets.

        A shadow cascade's static depth goes into the tile receivers read, on the GPU, so
        only the casters that moved are drawn again. Leaves ``destination`` bound.
        """
        destination.use()
        # A blit is clipped by the scissor box (the last clear's tile): open it to the whole.
        destination.scissor = (0, 0, *destination.size)
        self._bind(GL_READ_FRAMEBUFFER, source.glo)
        x, y, width, height = rect
        x1, y1 = x + width, y + height
        self._blit(x, y, x1, y1, x, y, x1, y1, GL_DEPTH_BUFFER_BIT, GL_NEAREST)
        destination.use()

    def copy_to_cube_face(
        self,
        source: moderngl.Framebuffer,
        cube: moderngl.TextureCube,
        face: int,
        size: int,
        unit: int,
    ) -> None:
        """Copy ``source``'s colour (``size`` square) into face ``face`` of ``cube``, on the GPU.

        The cube is bound through moderngl to texture ``unit`` first, so the raw call
        changes no binding moderngl does not know of.
        """
        source.use()
        cube.use(unit)
        self._copy(GL_TEXTURE_CUBE_MAP_POSITIVE_X + face, 0, 0, 0, 0, 0, size, size)


def load_raw_gl(ctx: moderngl.Context) -> RawGL | None:
    """The raw calls above for ``ctx``, or None where the driver's loader cannot give them."""
    functions = gl_functions(ctx, _SIGNATURES)
    if functions is None:
        log.info("raw GL calls unavailable: copying through moderngl instead")
        return None
    return RawGL(functions)
