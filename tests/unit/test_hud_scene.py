"""HUD components in scene files: text and image tables load, save back, and bad ones say why."""

from __future__ import annotations

import shutil
import textwrap
import tomllib
from pathlib import Path

import pytest

from engine.components import Name, ScreenImage, ScreenText
from engine.errors import SceneError
from engine.resources.fonts import system_font_path
from engine.scene import (
    Scene,
    SceneLoadError,
    dumps_scene,
    loads_scene,
    save_scene,
    scene_from_world,
    world_snapshot,
)
from engine.world import World
from tests.conftest import ASSETS, SHADERS

HUD_SCENE = """\
[scene]
name = "hud"
version = 1
passes = ["skybox"]

[[entities]]
name = "camera"
camera = {}

[[entities]]
name = "score"
text = { value = "Score 0", anchor = "top_left", size = 24 }

[[entities]]
name = "banner"
text = { value = "Ready?", anchor = "centre", offset = [0, -40], colour = [1, 0.8, 0.2, 1], font = "fonts/hud.ttf", align = "centre", wrap = 300, visible = false }

[[entities]]
name = "heart"
image = { texture = "textures/crate.png", anchor = "bottom_right", offset = [-16, -16], size = [32, 32], tint = [1, 0, 0, 1] }
"""  # noqa: E501


def write_level(tmp_path: Path, text: str) -> Path:
    """A level with a font beside it (the scene's folder is searched first)."""
    level = tmp_path / "levels" / "hud.toml"
    (level.parent / "fonts").mkdir(parents=True, exist_ok=True)
    font = system_font_path()
    assert font is not None, "no system font: the HUD's default needs one"
    shutil.copy(font, level.parent / "fonts" / "hud.ttf")
    level.write_text(text)
    return level


def load(text: str, tmp_path: Path) -> Scene:
    level = write_level(tmp_path, text)
    return loads_scene(
        text, path=level, asset_roots=[ASSETS], shader_roots=[SHADERS], passes=["skybox"]
    )


def error_for(text: str, tmp_path: Path) -> str:
    with pytest.raises(SceneError) as caught:
        load(textwrap.dedent(text).lstrip("\n"), tmp_path)
    assert isinstance(caught.value, SceneLoadError)
    return str(caught.value)


def test_text_and_image_tables_become_components(tmp_path: Path, world: World):
    ids = load(HUD_SCENE, tmp_path).instantiate(world)
    score = world.component(ids["score"], ScreenText)
    assert (score.value, score.anchor, score.size, score.font) == ("Score 0", "top_left", 24, None)
    assert score.colour == (1.0, 1.0, 1.0, 1.0) and score.visible and score.wrap == 0.0
    banner = world.component(ids["banner"], ScreenText)
    assert banner.offset == (0.0, -40.0) and banner.font == "fonts/hud.ttf"
    assert (banner.align, banner.wrap, banner.visible) == ("centre", 300.0, False)
    heart = world.component(ids["heart"], ScreenImage)
    assert heart.texture == "textures/crate.png" and heart.size == (32.0, 32.0)
    assert heart.tint == (1.0, 0.0, 0.0, 1.0) and heart.anchor == "bottom_right"


def test_load_save_load_gives_the_same_hud(tmp_path: Path, world: World):
    scene = load(HUD_SCENE, tmp_path)
    scene.instantiate(world)
    saved = save_scene(scene_from_world(world, like=scene), tmp_path / "levels" / "saved.toml")
    again = loads_scene(
        saved.read_text(),
        path=saved,
        asset_roots=[ASSETS],
        shader_roots=[SHADERS],
        passes=["skybox"],
    )
    second = World()
    try:
        again.instantiate(second)
        assert world_snapshot(second) == world_snapshot(world)
    finally:
        second.delete()
    # Unchanged, the file saves back as written: the faithful saver keeps its text.
    assert saved.read_text() == HUD_SCENE


def test_a_score_set_from_code_saves_only_what_differs(world: World):
    world.create_entity(Name("score"), ScreenText("Score 12", size=24.0))
    document = tomllib.loads(dumps_scene(scene_from_world(world)))
    (entity,) = document["entities"]
    assert entity["text"] == {"value": "Score 12", "size": 24.0}


def test_unknown_anchor_names_the_field_the_choices_and_a_suggestion(tmp_path: Path):
    message = error_for(
        """
        [[entities]]
        name = "score"
        text = { value = "Score 0", anchor = "top_lft" }
        """,
        tmp_path,
    )
    assert "entity 'score': text.anchor" in message
    assert "'top_left'" in message and "'bottom_right'" in message and "'top_lft'" in message
    assert "did you mean 'top_left'?" in message


def test_missing_font_file_names_the_file_and_the_field(tmp_path: Path):
    message = error_for(
        """
        [[entities]]
        name = "score"
        text = { value = "Score 0", font = "fonts/hdu.ttf" }
        """,
        tmp_path,
    )
    assert "entity 'score': text.font" in message
    assert "'fonts/hdu.ttf'" in message and "font file" in message and "not found" in message
    assert "did you mean 'fonts/hud.ttf'?" in message


def test_a_file_that_is_not_a_font_is_refused_at_load(tmp_path: Path):
    level = write_level(tmp_path, "")
    (level.parent / "fonts" / "broken.ttf").write_bytes(b"not a font at all")
    message = error_for(
        """
        [[entities]]
        name = "score"
        text = { value = "Score 0", font = "fonts/broken.ttf" }
        """,
        tmp_path,
    )
    assert "entity 'score': text.font" in message
    assert "broken.ttf" in message and "not a font file FreeType can read" in message


@pytest.mark.parametrize(
    ("table", "pieces"),
    [
        ('text = { value = "x", size = 0 }', ["text.size", "from 1 to 1000", "0"]),
        ('text = { value = "x", align = "middle" }', ["text.align", "'centre'", "'middle'"]),
        ('text = { value = "x", offset = [1] }', ["text.offset", "an array of 2 numbers"]),
        ("image = {}", ["image.texture", "nothing"]),
        ('image = { texture = "textures/crat.png" }', ["image.texture", "crat.png", "crate.png"]),
    ],
)
def test_bad_hud_fields_name_entity_field_expected_and_found(
    table: str, pieces: list[str], tmp_path: Path
):
    message = error_for(f'[[entities]]\nname = "hud"\n{table}\n', tmp_path)
    assert "entity 'hud'" in message
    for piece in pieces:
        assert piece in message, (piece, message)
