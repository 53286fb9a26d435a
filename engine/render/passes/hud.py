"""HudPass: a game's text and images over the picture, anchored to the screen, in points.

Every visible :class:`ScreenText` and :class:`ScreenImage` is drawn after the scene and
before the help, stats and error overlays. Per frame the pass lays out all of them with
numpy (:mod:`engine.render.hud_layout`), writes the vertices into one stream buffer and
draws one call per glyph atlas and per image texture, so a score that changes every
frame costs a little CPU and no new GL object.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

import moderngl
import numpy as np

from engine.components import Name, OverlayState, ScreenImage, ScreenText
from engine.errors import ResourceError
from engine.render.binding import set_uniform
from engine.render.frame import Frame
from engine.render.glyphs import GlyphAtlas
from engine.render.hud_layout import (
    ALIGNS,
    ANCHORS,
    FLOATS_PER_VERTEX,
    layout,
    pack_colours,
    place,
    quads,
    wrap,
)
from engine.render.pass_base import Phase, RenderPass
from engine.render.state import OVERLAY
from engine.render.stream import QuadStream
from engine.resources.fonts import open_font, system_font_path
from engine.resources.manager import ResourceManager

log = logging.getLogger(__name__)

TEXT_PROGRAM = "text"  # the overlays' program: pixel positions, coverage in red
IMAGE_PROGRAM = "text@hud_image"  # the same vertex stage, an image's colours times a tint
MAX_PX = 2048  # a line height beyond this is refused (an atlas could not hold its glyphs)
IDLE_FRAMES = 600  # an atlas no string used for this long is released
MAX_WRAPPED = 1024  # wrapped strings remembered, by text, width and atlas
IMAGE_UV = np.array([[0.0, 1.0, 1.0, 0.0]], np.float32)  # textures are bottom row first


def _pixel_ratio(frame: Frame) -> float:
    return next((s.pixel_ratio for _, s in frame.world.query_component(OverlayState)), 1.0)


class HudPass(RenderPass):
    """Draw the scene's :class:`ScreenText` and :class:`ScreenImage` entities.

    Bad input from code (an unknown anchor, a missing font or texture) is said once in
    the log and that entity is skipped; the frame goes on.
    """

    name = "hud"
    phase = Phase.OVERLAY
    before = ("help_overlay", "stats_overlay", "error_banner")
    state = OVERLAY
    query = (ScreenText,)
    programs = (TEXT_PROGRAM, IMAGE_PROGRAM)

    def __init__(self) -> None:
        super().__init__()
        self.atlases: dict[tuple[str | None, int], GlyphAtlas] = {}
        self._used: dict[tuple[str | None, int], int] = {}
        self._paths: dict[str | None, str | None] = {}
        self._wrapped: dict[tuple[str, float, int], str] = {}
        self._stream: QuadStream | None = None
        self._draws: list[tuple[str, Any, int, int]] = []  # program, texture, first quad, quads
        self._vertices = np.zeros((0, FLOATS_PER_VERTEX), np.float32)
        # Last frame's vertices by atlas or texture, with what they were laid out from: a
        # HUD that did not change is neither laid out nor uploaded again.
        self._laid: dict[Any, tuple[tuple[Any, ...], np.ndarray]] = {}
        self._laying: dict[Any, tuple[tuple[Any, ...], np.ndarray]] = {}
        self._styles: dict[Any, tuple[Any, ...]] = {}  # last frame's style arrays, by atlas
        self._styling: dict[Any, tuple[Any, ...]] = {}
        self._chunks: list[np.ndarray] = []
        self._written: list[np.ndarray] | None = None  # the chunks the buffer holds
        self._warned: set[tuple[Any, ...]] = set()
        self._frames = 0

    def setup(self, ctx: moderngl.Context, resources: ResourceManager) -> None:
        super().setup(ctx, resources)
        self._stream = QuadStream(ctx, "2f 2f 4f1", "in_position", "in_uv", "in_colour")

    # ---- CPU work: before any pass draws ----------------------------------------------

    def prepare(self, frame: Frame) -> None:
        self._frames += 1
        self._draws = []
        chunks: list[np.ndarray] = []
        ratio = _pixel_ratio(frame)
        self._prepare_images(frame, ratio, chunks)
        self._prepare_text(frame, ratio, chunks)
        self._laid, self._laying = self._laying, {}
        self._styles, self._styling = self._styling, {}
        same = len(chunks) == len(self._chunks) and all(
            a is b for a, b in zip(chunks, self._chunks, strict=True)
        )
        if not same:  # (the same: keep last frame's list, so render knows it is written)
            if len(chunks) == 1:
                self._vertices = chunks[0]  # one atlas, no images: no copy
            else:
                self._vertices = np.concatenate(chunks) if chunks else self._vertices[:0]
            self._chunks = chunks
        self._forget_idle()

    def _reuse(self, key: Any, signature: tuple[Any, ...]) -> np.ndarray | None:
        """Last frame's vertices for ``key`` if they were laid out from ``signature``."""
        laid = self._laid.get(key)
        if laid is not None and laid[0] == signature:
            self._laying[key] = laid
            return laid[1]
        return None

    def _keep(self, key: Any, signature: tuple[Any, ...], vertices: np.ndarray) -> np.ndarray:
        self._laying[key] = (signature, vertices)
        return vertices

    def _prepare_text(self, frame: Frame, ratio: float, chunks: list[np.ndarray]) -> None:
        # Grouped by the component's own (font, size) first: a dict look-up per entity,
        # then one rounding to pixels per group, not per entity.
        by_size: dict[tuple[str | None, float], list[tuple[int, ScreenText]]] = {}
        for pair in frame.world.query_component(ScreenText):
            text = pair[1]
            if text.visible and text.value:
                group = by_size.get((text.font, text.size))
                if group is None:
                    group = by_size[(text.font, text.size)] = []
                group.append(pair)
        groups: dict[tuple[str | None, int], list[tuple[int, ScreenText]]] = {}
        for (font, size), group in by_size.items():
            key = (font, min(MAX_PX, max(1, round(size * ratio))))
            groups[key] = groups[key] + group if key in groups else group
        start = sum(c.shape[0] for c in chunks) // 4  # in quads, after the images
        for key, group in groups.items():
            atlas = self._atlas(frame, key, group)
            if atlas is None:
                continue
            vertices = self._lay_out(frame, key, atlas, group, ratio)
            if vertices.shape[0]:
                chunks.append(vertices)
                self._draws.append((TEXT_PROGRAM, atlas, start, vertices.shape[0] // 4))
                start += vertices.shape[0] // 4

    def _lay_out(
        self,
        frame: Frame,
        key: tuple[str | None, int],
        atlas: GlyphAtlas,
        group: list[tuple[int, ScreenText]],
        ratio: float,
    ) -> np.ndarray:
        # A game changes the strings every frame and their style (anchor, offset,
        # colour) rarely: the style's numbers are turned into arrays only when it changes.
        style = [(t.anchor, t.align, t.offset, t.colour) for _, t in group]
        numbers = self._numbers(frame, key, group, style, ratio)
        if numbers is None:
            group = [(e, t) for e, t in group if self._valid(frame, e, t)]
            style = [(t.anchor, t.align, t.offset, t.colour) for _, t in group]
            numbers = self._numbers(frame, key, group, style, ratio) if group else None
            if numbers is None:
                return self._vertices[:0]
        strings = [t.value if not t.wrap else self._wrap(atlas, t, ratio) for _, t in group]
        signature = (strings, style, frame.viewport, ratio, atlas)  # the atlas by identity
        reused = self._reuse(key, signature)
        if reused is not None:
            return reused
        anchors, offsets, aligns, colours = numbers
        vertices = layout(atlas, strings, anchors, offsets, aligns, colours, frame.viewport)
        return self._keep(key, signature, vertices)

    def _numbers(
        self,
        frame: Frame,
        key: tuple[str | None, int],
        group: list[tuple[int, ScreenText]],
        style: list[tuple[Any, ...]],
        ratio: float,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        """Anchors, offsets in pixels, align fractions and packed colours of ``style``;
        last frame's arrays when it is the same; None if an anchor or align is unknown."""
        cached = self._styles.get(key)
        if cached is not None and cached[0] == style and cached[1] == ratio:
            self._styling[key] = cached
            return cached[2]
        try:
            rows = [(*ANCHORS[a], ALIGNS[al], *o, *c) for a, al, o, c in style]
        except KeyError:
            return None
        table = np.array(rows, np.float32).reshape(-1, 9)
        numbers = (table[:, 0:2], table[:, 3:5] * ratio, table[:, 2], pack_colours(table[:, 5:9]))
        self._styling[key] = (style, ratio, numbers)
        return numbers

    def _prepare_images(self, frame: Frame, ratio: float, chunks: list[np.ndarray]) -> None:
        by_texture: dict[str, list[tuple[int, ScreenImage]]] = {}
        for entity, image in frame.world.query_component(ScreenImage):
            if image.visible:
                by_texture.setdefault(image.texture, []).append((entity, image))
        start = 0
        for name, group in by_texture.items():
            texture = self._texture(frame, name, group)
            if texture is None:
                continue
            group = [(e, i) for e, i in group if i.anchor in ANCHORS or self._valid(frame, e, i)]
            if not group:
                continue
            rows = [(i.anchor, *i.offset, *i.size, *i.tint) for _, i in group]
            signature = (rows, texture.size, frame.viewport, ratio)
            vertices = self._reuse(("image", name), signature)
            if vertices is None:
                vertices = self._keep(
                    ("image", name), signature, self._image_quads(frame, texture, group, ratio)
                )
            chunks.append(vertices)
            self._draws.append((IMAGE_PROGRAM, name, start, len(group)))
            start += len(group)

    def _image_quads(
        self,
        frame: Frame,
        texture: moderngl.Texture,
        group: list[tuple[int, ScreenImage]],
        ratio: float,
    ) -> np.ndarray:
        sizes = np.array([i.size for _, i in group], np.float32)
        own = (sizes == 0.0).all(axis=1)
        sizes[own] = texture.size  # (0, 0): the image's pixels as points
        sizes *= ratio
        anchors = np.array([ANCHORS[i.anchor] for _, i in group], np.float32)
        offsets = np.array([i.offset for _, i in group], np.float32) * ratio
        corner = place(sizes, anchors, offsets, frame.viewport)
        rects = np.concatenate([corner, np.round(sizes)], axis=1)
        tints = pack_colours(np.array([i.tint for _, i in group], np.float32))
        return quads(rects, np.repeat(IMAGE_UV, len(group), axis=0), tints)

    # ---- drawing ------------------------------------------------------------------------

    def render(self, frame: Frame) -> None:
        if not self._draws or self._stream is None or self.resources is None:
            return
        if self._chunks is not self._written:  # an unchanged HUD draws last frame's buffer
            self._stream.write(self._vertices)
            self._written = self._chunks
        frame.apply_state(self.state)
        frame.target.use()
        viewport = (float(frame.viewport[0]), float(frame.viewport[1]))
        for program_name, source, first, count in self._draws:
            program = self.resources.program(program_name)
            set_uniform(program, "u_viewport", viewport)
            if isinstance(source, GlyphAtlas):
                source.texture.use(0)
                set_uniform(program, "u_atlas", 0)
            else:
                self.resources.texture(source, repeat=False).use(0)
                set_uniform(program, "u_image", 0)
            self._stream.draw(program, first, count)
            frame.counters.draw_calls += 1

    # ---- fonts, textures, wrapping -----------------------------------------------------

    def _atlas(
        self, frame: Frame, key: tuple[str | None, int], group: list[tuple[int, ScreenText]]
    ) -> GlyphAtlas | None:
        atlas = self.atlases.get(key)
        if atlas is None:
            font, size_px = key
            try:
                path = self._font_path(font)
                atlas = GlyphAtlas(self._context(), open_font(path, size_px), size_px)
            except ResourceError as exc:
                entity = group[0][0]
                self._warn(("font", font), f"{_who(frame, entity)}: text.font: {exc}; not drawn")
                return None
            self.atlases[key] = atlas
        self._used[key] = self._frames
        return atlas

    def _font_path(self, font: str | None) -> str | None:
        if font not in self._paths:
            if font is None:
                self._paths[None] = system_font_path()  # fontconfig: once, not every frame
            else:
                assert self.resources is not None
                self._paths[font] = str(self.resources.assets.find(font))
        return self._paths[font]

    def _texture(
        self, frame: Frame, name: str, group: list[tuple[int, ScreenImage]]
    ) -> moderngl.Texture | None:
        assert self.resources is not None
        try:
            return self.resources.texture(name, repeat=False)
        except ResourceError as exc:
            entity = group[0][0]
            self._warn(("texture", name), f"{_who(frame, entity)}: image.texture: {exc}")
            return None

    def _wrap(self, atlas: GlyphAtlas, text: ScreenText, ratio: float) -> str:
        key = (text.value, text.wrap * ratio, id(atlas))
        wrapped = self._wrapped.get(key)
        if wrapped is None:
            if len(self._wrapped) >= MAX_WRAPPED:
                self._wrapped.clear()
            wrapped = self._wrapped[key] = wrap(atlas, text.value, text.wrap * ratio)
        return wrapped

    def _valid(self, frame: Frame, entity: int, component: ScreenText | ScreenImage) -> bool:
        """Whether a component's anchor and align are known; says once when not."""
        table = "text" if isinstance(component, ScreenText) else "image"
        checks: list[tuple[str, str, Mapping[str, object]]] = [
            ("anchor", component.anchor, ANCHORS)
        ]
        if isinstance(component, ScreenText):
            checks.append(("align", component.align, ALIGNS))
        for field, value, known in checks:
            if value not in known:
                choices = ", ".join(repr(k) for k in known)
                self._warn(
                    (entity, field, value),
                    f"{_who(frame, entity)}: {table}.{field}: expected one of {choices}, "
                    f"found {value!r}; not drawn",
                )
                return False
        return True

    def _warn(self, key: tuple[Any, ...], message: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            log.warning("%s", message)

    def _context(self) -> moderngl.Context:
        assert self.ctx is not None, "the hud pass drew before its setup()"
        return self.ctx

    def _forget_idle(self) -> None:
        """Release atlases nothing drew with for a while (a size that was animated, say)."""
        for key in [k for k, used in self._used.items() if self._frames - used > IDLE_FRAMES]:
            self.atlases.pop(key).release()
            del self._used[key]
            self._wrapped.clear()  # keyed by atlas id, which may be reused

    def release(self) -> None:
        for atlas in self.atlases.values():
            atlas.release()
        self.atlases.clear()
        self._used.clear()
        self._wrapped.clear()
        self._laid.clear()
        self._laying.clear()
        self._styles.clear()
        self._styling.clear()
        self._chunks, self._written = [], None
        if self._stream is not None:
            self._stream.release()
            self._stream = None


def _who(frame: Frame, entity: int) -> str:
    """How a message names an entity: by its scene name when it has one."""
    name = frame.world.try_component(entity, Name)
    return f"entity {name.value!r}" if name is not None else f"entity {entity}"
