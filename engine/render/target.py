"""An offscreen framebuffer to render into and read back (never the window's default one)."""

from __future__ import annotations

import moderngl
import numpy as np
from PIL import Image


class OffscreenTarget:
    """RGBA8 colour texture plus a 24-bit depth renderbuffer."""

    def __init__(self, ctx: moderngl.Context, size: tuple[int, int]) -> None:
        self.ctx = ctx
        self.size = size
        self.colour = ctx.texture(size, 4)
        self.depth = ctx.depth_renderbuffer(size)
        self.framebuffer = ctx.framebuffer(
            color_attachments=[self.colour], depth_attachment=self.depth
        )

    def read_pixels(self) -> np.ndarray:
        """RGB pixels, top row first, as uint8 (height, width, 3)."""
        data = self.framebuffer.read(components=3, alignment=1)
        w, h = self.size
        return np.flipud(np.frombuffer(data, dtype=np.uint8).reshape(h, w, 3)).copy()

    def read_image(self) -> Image.Image:
        return Image.fromarray(self.read_pixels(), "RGB")

    def release(self) -> None:
        self.framebuffer.release()
        self.colour.release()
        self.depth.release()
