"""The hud pass, rendered headless: where text and images land, their colour, size, wrapping
and alignment, that a resize keeps the anchor, and that changing strings make no GL objects.

Each picture is a HUD over a plain black frame (the pipeline is the hud pass alone, over
the renderer's clear), so every pixel that is not black is the HUD's; positions are
checked against the anchors with the font's own metrics, to a pixel or two.
"""

from __future__ import annotations

import logging
import random
import string

import moderngl
import numpy as np
import pytest

from engine.components import Camera, Name, OverlayState, ScreenImage, ScreenText
from engine.render.glyphs import REPLACEMENT, GlyphAtlas
from engine.render.hud_layout import ANCHORS
from engine.render.passes.hud import HudPass
from engine.render.pipeline import Pipeline
from engine.render.stream import QuadStream
from engine.render.target import OffscreenTarget
from engine.renderer import Renderer
from engine.resources.finder import AssetFinder
from engine.resources.fonts import open_font, system_font_path
from engine.resources.manager import ResourceManager
from engine.world import World
from game.still import StillOptions, render_still
from tests.conftest import ASSETS, SHADERS

SIZE = (320, 180)
RED = (1.0, 0.0, 0.0, 1.0)


@pytest.fixture
def resources(ctx):
    manager = ResourceManager(ctx, AssetFinder([ASSETS]), [SHADERS])
    yield manager
    manager.close()


@pytest.fixture
def hud(ctx, resources):
    renderer = Renderer(ctx, resources, Pipeline.from_names(["hud"]))
    yield renderer
    renderer.release()


@pytest.fixture
def scene(world: World) -> World:
    world.create_entity(Camera())  # a frame needs one; the hud pass ignores it
    return world


def draw(ctx, renderer: Renderer, world: World, size=SIZE) -> np.ndarray:
    """The frame (top row first, RGB ints) with the HUD over the renderer's black clear."""
    target = OffscreenTarget(ctx, size)
    try:
        renderer.draw(world, target.framebuffer, size, 0.0)
        return target.read_pixels().astype(int)
    finally:
        target.release()


def ink(pixels: np.ndarray) -> tuple[int, int, int, int]:
    """Bounding box (x0, y0, x1, y1), exclusive ends, of every pixel that is not black."""
    ys, xs = np.nonzero((pixels != (0, 0, 0)).any(axis=2))
    assert xs.size, "nothing was drawn"
    return int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1


def atlas_of(renderer: Renderer):
    hud = renderer.pipeline.get("hud")
    assert isinstance(hud, HudPass)
    (atlas,) = hud.atlases.values()
    return atlas


@pytest.mark.parametrize("anchor", list(ANCHORS))
def test_each_anchor_puts_the_text_against_its_screen_point(ctx, hud, scene, anchor):
    scene.create_entity(ScreenText("HUD", anchor=anchor, size=20.0, colour=RED))
    x0, y0, x1, y1 = ink(draw(ctx, hud, scene))
    atlas = atlas_of(hud)
    width = atlas.width("HUD")
    fx, fy = ANCHORS[anchor]
    # The block is the string's advance wide and one line high; "H" inks from the cap
    # height to the baseline inside it, a pixel or so in from its pen.
    left = round(fx * (SIZE[0] - width))
    top = round(fy * (SIZE[1] - atlas.line_height))
    assert left <= x0 <= left + 3 and left + width - 4 <= x1 <= left + width, (x0, x1)
    ascent, _ = atlas.font.getmetrics()
    cap_top = top + int(atlas.font.getbbox("H")[1])
    assert abs(y0 - cap_top) <= 1 and abs(y1 - (top + ascent)) <= 1, (y0, y1)


def test_a_resize_keeps_each_anchor(ctx, hud, scene):
    for anchor in ("bottom_right", "centre", "top_right"):
        scene.create_entity(Name(anchor), ScreenText("M", anchor=anchor, size=16.0))
    small = draw(ctx, hud, scene, (320, 180))
    large = draw(ctx, hud, scene, (500, 400))
    atlas = atlas_of(hud)
    w, h = atlas.width("M"), atlas.line_height
    for picture, (width, height) in ((small, (320, 180)), (large, (500, 400))):
        # Each anchor's block, where it must be for this size: ink there, none elsewhere.
        inked = (picture != (0, 0, 0)).any(axis=2)
        expected = np.zeros_like(inked)
        for fx, fy in ((1.0, 1.0), (0.5, 0.5), (1.0, 0.0)):
            x, y = round(fx * (width - w)), round(fy * (height - h))
            expected[y : y + h, x : x + int(w)] = True
            assert inked[y : y + h, x : x + int(w)].any(), (width, height, fx, fy)
        assert not (inked & ~expected).any(), "no ink outside the anchored blocks"


def test_colour_applies_and_only_the_text_changes(ctx, hud, scene):
    scene.create_entity(ScreenText("Colour", offset=(10.0, 10.0), colour=(0.0, 1.0, 0.0, 1.0)))
    pixels = draw(ctx, hud, scene)
    changed = (pixels != (0, 0, 0)).any(axis=2)
    assert (pixels[changed][:, [0, 2]] == 0).all(), "green text over black: no red or blue"
    assert pixels[changed][:, 1].max() == 255, "fully covered texels are the colour itself"
    assert changed[10:40, 10:80].mean() > 0.1 and not changed[:10].any(), "at the offset"


def test_size_and_pixel_ratio_scale_the_text(ctx, hud, scene):
    text = ScreenText("Size", offset=(8.0, 8.0), size=12.0)
    scene.create_entity(text)
    small = draw(ctx, hud, scene)
    text.size = 24.0
    large = draw(ctx, hud, scene)
    sx0, sy0, sx1, sy1 = ink(small)
    lx0, ly0, lx1, ly1 = ink(large)
    assert 1.8 <= (ly1 - ly0) / (sy1 - sy0) <= 2.2
    assert 1.8 <= (lx1 - lx0) / (sx1 - sx0) <= 2.2
    # 12 points on a screen of 2 pixels a point is the same picture as 24 points at 1:
    # offsets are points too.
    text.size, text.offset = 12.0, (4.0, 4.0)
    scene.create_entity(OverlayState(pixel_ratio=2.0))
    np.testing.assert_array_equal(draw(ctx, hud, scene), large)


def test_wrap_breaks_lines_at_spaces_within_the_width(ctx, hud, scene):
    words = "the quick brown fox jumps over the lazy dog"
    text = ScreenText(words, offset=(4.0, 4.0), size=14.0)
    scene.create_entity(text)
    x0, y0, x1, y1 = ink(draw(ctx, hud, scene))
    assert x1 - x0 > 200
    one_line = y1 - y0
    text.wrap = 100.0
    x0, y0, x1, y1 = ink(draw(ctx, hud, scene))
    atlas = atlas_of(hud)
    assert x1 - x0 <= 100
    assert y1 - y0 >= one_line + 2 * atlas.line_height, "at least three lines"


@pytest.mark.parametrize("align", ["left", "centre", "right"])
def test_align_lines_up_lines_inside_the_block(ctx, hud, scene, align):
    scene.create_entity(ScreenText("MMMMMM\nMM", anchor="centre", align=align, size=16.0))
    pixels = draw(ctx, hud, scene)
    atlas = atlas_of(hud)
    top = round((SIZE[1] - 2 * atlas.line_height) / 2)
    first = pixels[top : top + atlas.line_height]
    second = pixels[top + atlas.line_height : top + 2 * atlas.line_height]
    a0, _, a1, _ = ink(first)
    b0, _, b1, _ = ink(second)
    if align == "left":
        assert abs(a0 - b0) <= 1
    elif align == "right":
        assert abs(a1 - b1) <= 1
    else:
        assert abs((a0 + a1) - (b0 + b1)) <= 2


def test_unicode_beyond_ascii_draws_and_what_the_font_lacks_shows_as_a_question_mark(
    ctx, hud, scene
):
    text = ScreenText("é€Ω", offset=(4.0, 4.0), size=20.0)
    scene.create_entity(text)
    accented = draw(ctx, hud, scene)
    x0, _, x1, _ = ink(accented)
    assert x1 - x0 > 20, "three glyphs drawn"
    text.value = "\U000f0000"  # a private-use code point: no font has it
    missing = draw(ctx, hud, scene)
    text.value = "?"
    np.testing.assert_array_equal(missing, draw(ctx, hud, scene))


def test_images_land_at_their_anchor_with_their_size_and_tint(ctx, hud, scene):
    scene.create_entity(
        ScreenImage(
            "textures/crate.png",
            anchor="top_right",
            offset=(-4.0, 4.0),
            size=(32.0, 24.0),
            tint=(1.0, 0.0, 0.0, 1.0),
        )
    )
    scene.create_entity(ScreenImage("textures/stone.png", anchor="bottom_left", size=(16, 16)))
    pixels = draw(ctx, hud, scene)
    crate = pixels[4:28, SIZE[0] - 36 : SIZE[0] - 4]
    assert (crate[..., 1:] == 0).all() and (crate[..., 0] > 0).all(), "tinted red, opaque"
    stone = pixels[SIZE[1] - 16 :, :16]
    assert (stone != (0, 0, 0)).any(axis=2).all()
    elsewhere = pixels.copy()
    elsewhere[4:28, SIZE[0] - 36 : SIZE[0] - 4] = (0, 0, 0)
    elsewhere[SIZE[1] - 16 :, :16] = (0, 0, 0)
    assert (elsewhere == (0, 0, 0)).all(), "nothing outside the two images"


def test_an_image_of_size_zero_takes_its_own_pixels_as_points(ctx, hud, scene, resources):
    scene.create_entity(ScreenImage("textures/crate.png", anchor="centre"))
    scene.create_entity(OverlayState(pixel_ratio=0.25))
    width, height = resources.texture("textures/crate.png", repeat=False).size
    x0, y0, x1, y1 = ink(draw(ctx, hud, scene))
    assert (x1 - x0, y1 - y0) == (round(width / 4), round(height / 4))


def test_hidden_and_empty_entities_draw_nothing(ctx, hud, scene):
    scene.create_entity(ScreenText("hidden", visible=False))
    scene.create_entity(ScreenText(""))
    scene.create_entity(ScreenImage("textures/crate.png", visible=False))
    assert (draw(ctx, hud, scene) == (0, 0, 0)).all()


FACTORIES = (
    "buffer",
    "texture",
    "texture_array",
    "texture3d",
    "texture_cube",
    "depth_texture",
    "vertex_array",
    "simple_vertex_array",
    "program",
    "framebuffer",
    "simple_framebuffer",
    "renderbuffer",
    "depth_renderbuffer",
    "sampler",
    "query",
)


def test_strings_changing_every_frame_make_no_gl_objects(ctx, hud, scene, resources, monkeypatch):
    rng = random.Random(18)
    texts = [ScreenText("", anchor=rng.choice(list(ANCHORS))) for _ in range(200)]
    for text in texts:
        scene.create_entity(text)
    target = OffscreenTarget(ctx, SIZE)
    hud_pass = hud.pipeline.get("hud")
    assert isinstance(hud_pass, HudPass)

    def frame() -> None:
        for text in texts:  # fresh printable ASCII every frame, lengths changing too
            text.value = "".join(rng.choices(string.printable[:95], k=rng.randint(1, 30)))
        hud.draw(scene, target.framebuffer, SIZE, 0.0)

    try:
        for _ in range(3):  # bakes the glyphs, sizes the buffers
            frame()
        made: list[str] = []
        for name in FACTORIES:
            original = getattr(moderngl.Context, name, None)
            if original is None:
                continue

            def counted(self, *args, _name=name, _original=original, **kwargs):
                made.append(_name)
                return _original(self, *args, **kwargs)

            monkeypatch.setattr(moderngl.Context, name, counted)
        before = resources.stats()
        stream = hud_pass._stream
        assert stream is not None
        buffers = (stream.vertex_buffer.glo, stream.index_buffer.glo)
        textures = [a.texture.glo for a in hud_pass.atlases.values()]
        for _ in range(100):
            frame()
        ctx.finish()
        assert made == [], "a changing HUD made GL objects"
        assert resources.stats() == before
        assert (stream.vertex_buffer.glo, stream.index_buffer.glo) == buffers
        assert [a.texture.glo for a in hud_pass.atlases.values()] == textures
        assert len(hud_pass.atlases) == 1
    finally:
        target.release()


def test_one_draw_call_per_atlas_and_per_image_texture(ctx, hud, scene):
    for i in range(50):
        scene.create_entity(ScreenText(f"line {i}", offset=(0.0, 10.0 * i)))
    scene.create_entity(ScreenText("big", size=40.0))
    for i in range(5):
        scene.create_entity(ScreenImage("textures/crate.png", offset=(20.0 * i, 0.0)))
    target = OffscreenTarget(ctx, SIZE)
    try:
        hud.draw(scene, target.framebuffer, SIZE, 0.0)
        assert hud.pipeline.counters.draw_calls == 3  # two atlases, one texture
    finally:
        target.release()


def test_bad_values_set_from_code_are_said_once_and_skipped(ctx, hud, scene, caplog):
    scene.create_entity(Name("score"), ScreenText("Score", anchor="middle"))  # type: ignore[arg-type]
    scene.create_entity(Name("title"), ScreenText("Title", font="fonts/missing.ttf"))
    scene.create_entity(Name("icon"), ScreenImage("textures/missing.png"))
    scene.create_entity(Name("fine"), ScreenText("Fine", anchor="bottom", colour=RED))
    with caplog.at_level(logging.WARNING, logger="engine.render.passes.hud"):
        first = draw(ctx, hud, scene)
        second = draw(ctx, hud, scene)
    messages = [r.getMessage() for r in caplog.records]
    assert len(messages) == 3, messages  # once each, not every frame
    text = "\n".join(messages)
    assert "entity 'score': text.anchor: expected one of 'top_left'" in text and "'middle'" in text
    assert "entity 'title': text.font" in text and "fonts/missing.ttf" in text
    assert "entity 'icon': image.texture" in text and "textures/missing.png" in text
    np.testing.assert_array_equal(first, second)
    _, y0, _, _ = ink(first)
    assert y0 > SIZE[1] / 2, "only the good entity drew, at the bottom"


def test_a_still_of_a_scene_with_a_hud_draws_it(tmp_path):
    level = tmp_path / "hud.toml"
    sky = '[[entities]]\nname = "sky"\nskybox = { cubemap = "cubemaps/sky" }\n'
    camera = '[[entities]]\nname = "camera"\ncamera = {}\n'
    level.write_text('[scene]\npasses = ["skybox"]\n' + camera + sky)
    plain = np.asarray(render_still(StillOptions(size=SIZE, scene=level)))
    score = '[[entities]]\nname = "score"\ntext = { value = "Score 0", size = 24 }\n'
    level.write_text('[scene]\npasses = ["skybox"]\n' + camera + sky + score)
    hud = np.asarray(render_still(StillOptions(size=SIZE, scene=level)))
    changed = (plain != hud).any(axis=2)
    ys, xs = np.nonzero(changed)
    assert xs.size and xs.max() < SIZE[0] // 2 and ys.max() < 40, "the score, at the top left"


def test_a_hud_that_did_not_change_is_not_laid_out_or_uploaded_again(ctx, hud, scene, monkeypatch):
    writes: list[int] = []
    original = QuadStream.write

    def counted(self, vertices):
        writes.append(vertices.shape[0])
        original(self, vertices)

    monkeypatch.setattr(QuadStream, "write", counted)
    score = ScreenText("Score 1", offset=(4.0, 4.0))
    scene.create_entity(score)
    scene.create_entity(ScreenImage("textures/crate.png", anchor="right", offset=[-4, 0]))
    first = draw(ctx, hud, scene)
    second = draw(ctx, hud, scene)
    assert len(writes) == 1
    np.testing.assert_array_equal(first, second)
    score.value = "Score 2"
    third = draw(ctx, hud, scene)
    assert len(writes) == 2 and (third != second).any()


def test_a_number_set_as_the_value_is_shown_as_text(ctx, hud, scene):
    text = ScreenText("0", offset=(4.0, 4.0))
    scene.create_entity(text)
    zero = draw(ctx, hud, scene)
    text.value = 0  # type: ignore[assignment]
    assert text.value == "0"
    np.testing.assert_array_equal(draw(ctx, hud, scene), zero)


def test_a_full_atlas_shows_new_characters_as_question_marks(ctx, caplog):
    atlas = GlyphAtlas(ctx, open_font(system_font_path(), 64), 64)
    atlas.max_size = 256  # as large as it starts: no room to grow
    try:
        letters = np.array([ord(c) for c in string.ascii_letters + "àáâãäåçèéêëìíîïñòóôõö"])
        with caplog.at_level(logging.WARNING, logger="engine.render.glyphs"):
            ids = atlas.glyphs(letters)
        baked = ids[ids != REPLACEMENT]
        assert baked.size > 10 and (ids == REPLACEMENT).any(), "some baked, the rest '?'"
        assert np.unique(baked).size == baked.size
        assert len([r for r in caplog.records if "is full" in r.getMessage()]) == 1
        assert atlas.texture.size == (256, 256)
    finally:
        atlas.release()
