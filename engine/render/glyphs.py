"""Glyph atlases baked on demand: one texture per (font, pixel size), grown as text needs.

The overlays' atlas (engine.render.text) bakes printable ASCII up front in equal cells;
HUD text is a game's, so it may say anything a font has (accents, symbols, other
scripts). Here a glyph is baked the first time a string holds it, packed in shelves, and
its rectangle, bearing and advance are kept in arrays, so laying a string out is numpy
indexing, not a Python loop per character.
"""

from __future__ import annotations

import logging
import math
import unicodedata

import moderngl
import numpy as np
from PIL import Image, ImageDraw

from engine.resources.fonts import Font

log = logging.getLogger(__name__)

NEWLINE = 0  # glyph id of "\n": no ink, no advance; the layout starts a new line there
REPLACEMENT = 1  # glyph id of "?", shown for what the font lacks or cannot print
FIRST_SIZE = 256  # atlas side in texels to start with; doubled when it fills up
MAX_SIZE = 4096
PAD = 1  # texels kept clear round each glyph, so neighbours never bleed in
MISSING_PROBE = chr(0x10FFFF)  # a noncharacter: every font draws its "missing" box for it
UNPRINTABLE = ("Cc", "Cf", "Cs", "Co", "Cn", "Zl", "Zp")
# A quad's corners in the stream's order, as fractions of its rectangle (y down).
_CX = np.array([0, 1, 1, 0], np.float32)
_CY = np.array([0, 0, 1, 1], np.float32)


class GlyphAtlas:
    """One font at one pixel size: a coverage texture plus per-glyph metrics.

    Arrays indexed by glyph id: ``advance`` (pixels), ``box`` (x, y, width, height of
    the ink from the pen at the line's top), ``texels`` (x0, y0, x1, y1 in the texture).
    :meth:`glyphs` maps code points to ids, baking the new ones.
    """

    max_size = MAX_SIZE  # texels a side the atlas may grow to (a test makes it small)

    def __init__(self, ctx: moderngl.Context, font: Font, size_px: int) -> None:
        self.ctx = ctx
        self._full = False
        self.generation = 0  # grows when the texture is remade (bigger)
        self.font = font
        self.size_px = size_px
        ascent, descent = _metrics(font)
        self.line_height = ascent + descent
        self.image = np.zeros((FIRST_SIZE, FIRST_SIZE), np.uint8)  # CPU copy, top row first
        self.texture = self._make_texture()
        self.advance = np.zeros(64, np.float32)
        self.box = np.zeros((64, 4), np.float32)
        self.texels = np.zeros((64, 4), np.float32)
        self.count = 0
        self._ids = np.full(128, -1, np.int32)  # code point -> glyph id; -1: not baked yet
        self._shelf = (PAD, PAD, 0)  # x, y, height of the shelf being filled
        self._missing = _mask_key(font, MISSING_PROBE)
        self._add(0.0, (0, 0, 0, 0), (0, 0, 0, 0))  # NEWLINE
        self._ids[ord("\n")] = NEWLINE
        replacement = self._bake_all(["?"])[0]
        assert replacement == REPLACEMENT
        self._ids[ord("?")] = REPLACEMENT
        self._corners = np.zeros((0, 4, 5), np.float32)
        self.inked = np.zeros(0, bool)  # per glyph: has it ink? (kept with the corners)
        self._corners_key: tuple[int, int] | None = None

    # ---- looking glyphs up -----------------------------------------------------------

    def glyphs(self, codes: np.ndarray) -> np.ndarray:
        """Glyph ids of an array of code points, baking any not seen before."""
        if codes.size == 0:
            return np.zeros(0, np.int32)
        top = int(codes.max())
        if top >= self._ids.size:
            grown = np.full(max(top + 1, self._ids.size * 2), -1, np.int32)
            grown[: self._ids.size] = self._ids
            self._ids = grown
        ids = self._ids[codes]
        if (ids < 0).any():
            new = np.unique(codes[ids < 0])
            self._ids[new] = self._bake_all([chr(c) for c in new.tolist()])
            ids = self._ids[codes]
        return ids

    def width(self, text: str) -> float:
        """Advance width of ``text`` on one line, in pixels (for wrapping)."""
        codes = np.frombuffer(text.encode("utf-32-le", "replace"), np.uint32)
        return float(self.advance[self.glyphs(codes)].sum())

    def corners(self) -> np.ndarray:
        """Per glyph, its quad's four corners (top-left, top-right, bottom-right,
        bottom-left) as vertices (x, y, u, v, 0): x, y from the pen at the line's top in
        pixels, u, v in the texture, a slot for the colour. Laying text out gathers rows of
        this table; it is rebuilt only when glyphs were baked or the texture grew."""
        key = (self.count, self.generation)
        if self._corners_key != key:
            height, width = self.image.shape
            uv = self.texels[: self.count] / np.array([width, height, width, height], np.float32)
            box = self.box[: self.count]
            table = np.zeros((self.count, 4, 5), np.float32)
            table[..., 0] = box[:, 0:1] + _CX * box[:, 2:3]
            table[..., 1] = box[:, 1:2] + _CY * box[:, 3:4]
            table[..., 2] = uv[:, 0:1] + _CX * (uv[:, 2:3] - uv[:, 0:1])
            table[..., 3] = uv[:, 1:2] + _CY * (uv[:, 3:4] - uv[:, 1:2])
            self._corners, self._corners_key = table, key
            self.inked = box[:, 2] > 0  # spaces and newlines only move the pen
        return self._corners

    # ---- baking ----------------------------------------------------------------------

    def _bake_all(self, chars: list[str]) -> list[int]:
        """Bake ``chars`` and upload the rows they were drawn into in one write."""
        first_row = self._shelf[1]
        ids = [self._bake(char) for char in chars]
        last_row = min(self.image.shape[0], self._shelf[1] + self._shelf[2] + PAD)
        if last_row > first_row:
            band = np.ascontiguousarray(self.image[first_row:last_row])
            self.texture.write(
                band.tobytes(), viewport=(0, first_row, band.shape[1], band.shape[0])
            )
        return ids

    def _bake(self, char: str) -> int:
        if char == "\t":
            char = " "
        if unicodedata.category(char) in UNPRINTABLE:
            return REPLACEMENT
        advance = max(0, round(self.font.getlength(char)))
        box = self.font.getbbox(char)  # floats with the complex layout: cover every pixel
        left, top = math.floor(box[0]), math.floor(box[1])
        right, bottom = math.ceil(box[2]), math.ceil(box[3])
        w, h = right - left, bottom - top
        if w <= 0 or h <= 0:
            return self._add(float(advance), (0, 0, 0, 0), (0, 0, 0, 0))  # a space
        if not char.isspace() and _mask_key(self.font, char) == self._missing:
            return REPLACEMENT  # the font draws its missing-glyph box: show "?" instead
        placed = self._place(w, h)
        if placed is None:
            return REPLACEMENT  # the atlas is as large as it may grow: "?" from now on
        x, y = placed
        cell = Image.new("L", (w, h), 0)
        ImageDraw.Draw(cell).text((-left, -top), char, font=self.font, fill=255)
        self.image[y : y + h, x : x + w] = np.asarray(cell, np.uint8)
        return self._add(float(advance), (left, top, w, h), (x, y, x + w, y + h))

    def _place(self, w: int, h: int) -> tuple[int, int] | None:
        """Where a w x h glyph goes: along the current shelf, on a new one, or after growing."""
        while True:
            x, y, shelf_h = self._shelf
            height, width = self.image.shape
            if x + w + PAD > width:
                x, y, shelf_h = PAD, y + shelf_h + PAD, 0
            if y + h + PAD <= height and x + w + PAD <= width:
                self._shelf = (x + w + PAD, y, max(shelf_h, h))
                return x, y
            if not self._grow():
                return None

    def _grow(self) -> bool:
        """Double the atlas (a new texture: the only time the atlas makes a GL object)."""
        height, width = self.image.shape
        if max(height, width) * 2 > self.max_size:
            if not self._full:
                self._full = True
                log.warning(
                    "the glyph atlas for %d px text is full (%dx%d): new characters show as ?",
                    self.size_px,
                    width,
                    height,
                )
            return False
        grown = np.zeros((height * 2, width * 2), np.uint8)
        grown[:height, :width] = self.image
        self.image = grown
        self.texture.release()
        self.texture = self._make_texture()
        self.generation += 1
        log.debug("glyph atlas for %d px text grown to %dx%d", self.size_px, *grown.shape[::-1])
        return True

    def _make_texture(self) -> moderngl.Texture:
        height, width = self.image.shape
        texture = self.ctx.texture((width, height), 1, self.image.tobytes())
        # Nearest: glyphs are placed on whole pixels and drawn texel for texel.
        texture.filter = (moderngl.NEAREST, moderngl.NEAREST)
        texture.repeat_x = texture.repeat_y = False
        return texture

    def _add(self, advance: float, box: tuple[int, ...], texels: tuple[int, ...]) -> int:
        if self.count == self.advance.size:
            self.advance = np.resize(self.advance, self.count * 2)
            self.box = np.resize(self.box, (self.count * 2, 4))
            self.texels = np.resize(self.texels, (self.count * 2, 4))
        index = self.count
        self.advance[index] = advance
        self.box[index] = box
        self.texels[index] = texels
        self.count += 1
        return index

    def release(self) -> None:
        self.texture.release()


def _metrics(font: Font) -> tuple[int, int]:
    getmetrics = getattr(font, "getmetrics", None)
    if getmetrics is not None:
        ascent, descent = getmetrics()
        return int(ascent), int(descent)
    bottom = int(font.getbbox("Ag")[3])
    return bottom, 0


def _mask_key(font: Font, char: str) -> tuple[tuple[int, int], bytes]:
    mask = font.getmask(char)
    return mask.size, bytes(mask)
