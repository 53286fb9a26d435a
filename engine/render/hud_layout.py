"""Lay out every HUD string of one atlas at once: numpy over all their characters.

A HUD may change 200 strings a frame; a Python loop per character (or per glyph quad)
would cost milliseconds. Strings are joined, turned into glyph ids in one look-up, and
pen positions, line widths, block sizes, anchors and alignment come from cumulative
sums and segment reductions over that one array. Only wrapping is per string (and
cached by the pass), as it needs word boundaries.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from engine.render.glyphs import NEWLINE, GlyphAtlas

FLOATS_PER_VERTEX = 8  # x, y, u, v, r, g, b, a: the text program's layout
# Two triangles per quad, as (x, y) fractions of its rectangle; y grows downwards.
_CX = np.array([0, 1, 1, 0, 1, 0], np.float32)
_CY = np.array([0, 0, 1, 0, 1, 1], np.float32)

ANCHORS: dict[str, tuple[float, float]] = {
    "top_left": (0.0, 0.0),
    "top": (0.5, 0.0),
    "top_right": (1.0, 0.0),
    "left": (0.0, 0.5),
    "centre": (0.5, 0.5),
    "right": (1.0, 0.5),
    "bottom_left": (0.0, 1.0),
    "bottom": (0.5, 1.0),
    "bottom_right": (1.0, 1.0),
}
ALIGNS: dict[str, float] = {"left": 0.0, "centre": 0.5, "right": 1.0}


def quads(rects: np.ndarray, uvs: np.ndarray, colours: np.ndarray) -> np.ndarray:
    """Six vertices a rectangle: ``rects`` (x, y, w, h) in pixels, ``uvs`` (u0, v0, u1, v1)
    at its top-left and bottom-right corners, one RGBA each; shape (n * 6, 8)."""
    count = rects.shape[0]
    out = np.empty((count, 6, FLOATS_PER_VERTEX), np.float32)
    out[..., 0] = rects[:, 0:1] + _CX * rects[:, 2:3]
    out[..., 1] = rects[:, 1:2] + _CY * rects[:, 3:4]
    out[..., 2] = uvs[:, 0:1] + _CX * (uvs[:, 2:3] - uvs[:, 0:1])
    out[..., 3] = uvs[:, 1:2] + _CY * (uvs[:, 3:4] - uvs[:, 1:2])
    out[..., 4:] = colours[:, None, :]
    return out.reshape(count * 6, FLOATS_PER_VERTEX)


def place(
    sizes: np.ndarray, anchors: np.ndarray, offsets: np.ndarray, viewport: tuple[int, int]
) -> np.ndarray:
    """Top-left pixel of blocks of ``sizes`` (w, h) at ``anchors`` (fractions of the
    screen) moved by ``offsets``: whole pixels, so glyphs land on texel centres."""
    screen = np.array(viewport, np.float32)
    return np.round(anchors * (screen - sizes) + offsets)


def layout(
    atlas: GlyphAtlas,
    strings: Sequence[str],
    anchors: np.ndarray,
    offsets: np.ndarray,
    aligns: np.ndarray,
    colours: np.ndarray,
    viewport: tuple[int, int],
) -> np.ndarray:
    """Vertices for ``strings`` (none empty) drawn with ``atlas``; per string an anchor
    (n, 2), an offset in pixels (n, 2), an align fraction (n,) and an RGBA (n, 4)."""
    lengths = np.fromiter(map(len, strings), np.int64, len(strings))
    codes = np.frombuffer("".join(strings).encode("utf-32-le", "replace"), np.uint32)
    ids = atlas.glyphs(codes)
    advance = atlas.advance[ids]
    count = codes.size
    owner = np.repeat(np.arange(len(strings)), lengths)  # string of each character
    # A line starts at each string's first character and after each newline.
    starts = np.zeros(count, bool)
    starts[np.cumsum(lengths) - lengths] = True
    starts[1:] |= ids[:-1] == NEWLINE
    line = np.cumsum(starts) - 1  # line of each character, over all strings
    line_first = np.flatnonzero(starts)
    pen = np.cumsum(advance) - advance
    x_in_line = pen - pen[line_first][line]
    line_width = np.bincount(line, weights=advance, minlength=line_first.size)
    line_owner = owner[line_first]
    lines = np.bincount(line_owner, minlength=len(strings))
    first_line = np.cumsum(lines) - lines
    row = np.arange(line_first.size) - first_line[line_owner]
    height = atlas.line_height
    sizes = np.stack([np.maximum.reduceat(line_width, first_line), lines * height], axis=1)
    corner = place(sizes, anchors, offsets, viewport)
    line_x = corner[line_owner, 0] + np.round(
        aligns[line_owner] * (sizes[line_owner, 0] - line_width)
    )
    line_y = corner[line_owner, 1] + row * height
    box = atlas.box[ids]
    inked = box[:, 2] > 0  # spaces and newlines only move the pen
    rects = np.empty((int(inked.sum()), 4), np.float32)
    rects[:, 0] = line_x[line[inked]] + x_in_line[inked] + box[inked, 0]
    rects[:, 1] = line_y[line[inked]] + box[inked, 1]
    rects[:, 2:] = box[inked, 2:]
    return quads(rects, atlas.uv()[ids[inked]], colours[owner[inked]])


def wrap(atlas: GlyphAtlas, text: str, width: float) -> str:
    """``text`` with newlines put in at spaces so no line is wider than ``width`` pixels.

    Greedy, word by word; a word wider than the line keeps a line to itself (it is not
    cut). Existing newlines stay.
    """
    space = atlas.width(" ")
    out: list[str] = []
    for paragraph in text.split("\n"):
        line: list[str] = []
        used = 0.0
        for word in paragraph.split(" "):
            size = atlas.width(word)
            if line and used + space + size > width:
                out.append(" ".join(line))
                line, used = [word], size
            else:
                used += size + (space if line else 0.0)
                line.append(word)
        out.append(" ".join(line))
    return "\n".join(out)
