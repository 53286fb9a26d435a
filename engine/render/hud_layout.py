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

FLOATS_PER_VERTEX = 5  # x, y, u, v, then r, g, b, a as four bytes: "2f 2f 4f1"
# A quad's corners in the stream's order (engine.render.stream), as fractions (y down).
_CX = np.array([0, 1, 1, 0], np.float32)
_CY = np.array([0, 0, 1, 1], np.float32)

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


def pack_colours(colours: np.ndarray) -> np.ndarray:
    """RGBA floats (n, 4) as one float32-sized slot of four bytes each (n,): a vertex's
    colour costs one column to write instead of four."""
    rgba = np.clip(np.round(np.asarray(colours, np.float32) * 255.0), 0, 255).astype(np.uint8)
    return np.ascontiguousarray(rgba).view(np.float32).reshape(-1)


def quads(rects: np.ndarray, uvs: np.ndarray, colours: np.ndarray) -> np.ndarray:
    """Four vertices a rectangle: ``rects`` (x, y, w, h) in pixels, ``uvs`` (u0, v0, u1,
    v1) at its top-left and bottom-right corners, ``colours`` packed; shape (n * 4, 5)."""
    count = rects.shape[0]
    out = np.empty((count, 4, FLOATS_PER_VERTEX), np.float32)
    out[..., 0] = rects[:, 0:1] + _CX * rects[:, 2:3]
    out[..., 1] = rects[:, 1:2] + _CY * rects[:, 3:4]
    out[..., 2] = uvs[:, 0:1] + _CX * (uvs[:, 2:3] - uvs[:, 0:1])
    out[..., 3] = uvs[:, 1:2] + _CY * (uvs[:, 3:4] - uvs[:, 1:2])
    out[..., 4] = colours[:, None]
    return out.reshape(count * 4, FLOATS_PER_VERTEX)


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
    (n, 2), an offset in pixels (n, 2), an align fraction (n,) and a packed colour (n,)."""
    n = len(strings)
    lengths = np.fromiter(map(len, strings), np.int64, n)
    codes = np.frombuffer("".join(strings).encode("utf-32-le", "replace"), np.uint32)
    ids = atlas.glyphs(codes)
    corners = atlas.corners()  # after glyphs(): it may have baked new ones
    # take() rather than fancy indexing throughout: measured 1.5x faster on these sizes.
    advance = atlas.advance.take(ids)
    owner = np.repeat(np.arange(n), lengths)  # string of each character
    begins = np.cumsum(lengths) - lengths
    pen = np.cumsum(advance) - advance
    height = atlas.line_height
    breaks = ids == NEWLINE
    if not breaks.any():  # one line a string: the common case, a third of the work
        sizes = np.empty((n, 2), np.float32)
        sizes[:, 0] = np.add.reduceat(advance, begins)
        sizes[:, 1] = height
        corner = place(sizes, anchors, offsets, viewport)
        x = pen + np.repeat(corner[:, 0] - pen.take(begins), lengths)
        y = np.repeat(corner[:, 1], lengths)
    else:
        x, y = _lines(pen, advance, owner, begins, breaks, height, anchors, offsets, aligns,
                      viewport)  # fmt: skip
    keep = np.flatnonzero(atlas.inked.take(ids))
    out = corners.take(ids.take(keep), axis=0)  # (glyphs, 4 corners, 5): x, y, u, v, colour
    out[..., 0] += x.take(keep)[:, None]
    out[..., 1] += y.take(keep)[:, None]
    out[..., 4] = colours.take(owner.take(keep))[:, None]
    return out.reshape(-1, FLOATS_PER_VERTEX)


def _lines(
    pen: np.ndarray,
    advance: np.ndarray,
    owner: np.ndarray,
    begins: np.ndarray,
    breaks: np.ndarray,
    height: int,
    anchors: np.ndarray,
    offsets: np.ndarray,
    aligns: np.ndarray,
    viewport: tuple[int, int],
) -> tuple[np.ndarray, np.ndarray]:
    """Pen x and line top y of each character of strings that hold newlines."""
    n = begins.size
    starts = np.zeros(pen.size, bool)  # a line starts each string and after each newline
    starts[begins] = True
    starts[1:] |= breaks[:-1]
    line = np.cumsum(starts) - 1  # line of each character, over all strings
    line_first = np.flatnonzero(starts)
    x_in_line = pen - pen[line_first][line]
    line_width = np.bincount(line, weights=advance, minlength=line_first.size)
    line_owner = owner[line_first]
    lines = np.bincount(line_owner, minlength=n)
    first_line = np.cumsum(lines) - lines
    row = np.arange(line_first.size) - first_line[line_owner]
    sizes = np.stack([np.maximum.reduceat(line_width, first_line), lines * height], axis=1)
    corner = place(sizes, anchors, offsets, viewport)
    spare = sizes[line_owner, 0] - line_width
    line_x = corner[line_owner, 0] + np.round(aligns[line_owner] * spare)
    line_y = corner[line_owner, 1] + row * height
    return line_x[line] + x_in_line, line_y[line]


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
