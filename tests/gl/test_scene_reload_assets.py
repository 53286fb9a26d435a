"""A saved scene naming an asset that exists but does not load keeps the game running.

Through the game's own :class:`SceneReloadStep` on a headless stand-in for the app
(``tools/soak.py``'s :class:`HeadlessGame`): every asset the new scene names is loaded in
the contained reload step, before the world changes, so a bad one refuses the save with
one log line and a banner line naming the scene file, the entity, the field and the
problem; frames go on with the running scene, and a fixed save recovers.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from PIL import Image

from engine.components import Name, ReloadErrors
from engine.live_reload import SceneReloadStep
from engine.scene import SceneLoader
from engine.scene.assets import load_named_assets, named_assets
from tests.conftest import ASSETS, SHADERS
from tools.hostile_files import FACES, blank_png, truncated_png
from tools.soak import HeadlessGame, write_atomically

LEVEL = """\
[scene]
name = "assets"
passes = ["skybox", "terrain", "lit"]

[[entities]]
name = "camera"
camera = { position = [0.0, 0.0, 6.0] }

[[entities]]
name = "sky"
skybox = { cubemap = "cubemaps/sky" }
"""
LIGHT = '\n[[entities]]\nname = "sun"\nlight = { position = [0.0, 5.0, 5.0], radius = 100.0 }\n'


def textured(texture: str) -> str:
    return (
        '\n[[entities]]\nname = "block"\ntransform = {}\nmesh = { kind = "cube" }\n'
        'terrain = {}\n\n[entities.material]\nprogram = "terrain"\n'
        f'textures = {{ u_diffuse = "{texture}", u_bump = "textures/rock_normal.png" }}\n'
    )


def ground(heightmap: str) -> str:
    return (
        '\n[[entities]]\nname = "ground"\ntransform = {}\n'
        f'mesh = {{ kind = "heightmap", source = "{heightmap}" }}\nterrain = {{}}\n\n'
        '[entities.material]\nprogram = "terrain"\n'
        'textures = { u_diffuse = "textures/rock.png", u_bump = "textures/rock_normal.png" }\n'
    )


def skybox(folder: str) -> str:
    return LEVEL.replace("cubemaps/sky", folder)


def model(source: str) -> str:
    return f'\n[[entities]]\nname = "statue"\ntransform = {{}}\nmodel = {{ source = "{source}" }}\n'


def mismatched_sky(folder: Path) -> None:
    sky = folder / "badsky"
    sky.mkdir()
    for i, face in enumerate(FACES):
        side = 16 if i == 0 else 8  # +X is twice the size of the others
        Image.new("RGB", (side, side), (10, 20, 30)).save(sky / f"{face}.png")


def model_with_a_truncated_image(folder: Path) -> None:
    """The boat, its hull texture a truncated PNG: the file parses (the loader reads it
    whole), the image is only decoded when a part is drawn."""
    text = (ASSETS / "models" / "boat.gltf").read_text()
    assert '"../textures/crate.png"' in text
    (folder / "boat.gltf").write_text(text.replace('"../textures/crate.png"', '"cut.png"'))
    truncated_png(folder / "cut.png")


# name -> (make the bad file in the scene's folder, the bad save, the good save, words)
Case = tuple[Callable[[Path], object], str, str, str]
CASES: dict[str, Case] = {
    "texture-12000x12000": (
        lambda f: blank_png(f / "huge.png", 12000, 12000),
        LEVEL + textured("huge.png"),
        LEVEL + textured("textures/rock.png"),
        "over the 256 MiB budget",
    ),
    "texture-truncated": (
        lambda f: truncated_png(f / "cut.png"),
        LEVEL + textured("cut.png"),
        LEVEL + textured("textures/rock.png"),
        "not a readable image",
    ),
    "sky-faces-mismatched": (
        mismatched_sky,
        skybox("badsky"),
        skybox("cubemaps/sunset"),
        "badsky",
    ),
    "terrain-raw-1000-bytes": (
        lambda f: (f / "new.raw").write_bytes(bytes(1000)),
        LEVEL + ground("new.raw"),
        LEVEL + ground("heightmaps/terrain.raw"),
        "1000 bytes is not a square number",
    ),
    "model-image-truncated": (
        model_with_a_truncated_image,
        LEVEL + LIGHT + model("boat.gltf"),
        LEVEL + LIGHT + model("models/boat.gltf"),
        "cut.png: not a readable image",
    ),
}
WHERE = {
    "texture-12000x12000": "entity 'block': material.textures.u_diffuse",
    "texture-truncated": "entity 'block': material.textures.u_diffuse",
    "sky-faces-mismatched": "entity 'sky': skybox.cubemap",
    "terrain-raw-1000-bytes": "entity 'ground': mesh.source",
    "model-image-truncated": "entity 'statue': model.source",
}


def frames_until(game: HeadlessGame, words: str, after: int) -> str:
    """Draw frames (as the app would) until a note with ``words`` comes; that note."""
    for _ in range(400):
        time.sleep(0.002)
        game.frame()
        found = [n for n in game.notes[after:] if words in n]
        if found:
            game.frame()
            return found[0]
    raise AssertionError(f"no {words!r} in {game.notes[after:]}")


def banner(game: HeadlessGame) -> list[str]:
    return [m for _, e in game.world.query_component(ReloadErrors) for m in e.messages]


def names(game: HeadlessGame) -> set[str]:
    return {n.value for _, n in game.world.query_component(Name)}


@pytest.mark.parametrize("case", list(CASES))
def test_a_save_naming_an_asset_that_does_not_load_keeps_the_game(
    case: str, tmp_path: Path, caplog: pytest.LogCaptureFixture
):
    make, bad, good, words = CASES[case]
    make(tmp_path)
    path = tmp_path / "level.toml"
    path.write_text(LEVEL)
    game = HeadlessGame(path, [SHADERS], size=(64, 36), measure_gpu=False)
    try:
        game.add_between_frames(SceneReloadStep(game.scene, game.loader, debounce=0.0))
        game.frame()
        running = names(game)
        with caplog.at_level(logging.DEBUG, logger="engine"):
            mark = len(game.notes)
            write_atomically(path, bad.encode())
            line = frames_until(game, "kept the running scene", mark)
            for _ in range(3):
                game.frame()  # the game goes on drawing the running scene
        assert line.startswith(f"{path}: {WHERE[case]}: ") and words in line, line
        assert "\n" not in line
        errors = [r for r in caplog.records if r.levelno >= logging.ERROR]
        assert [r.getMessage() for r in errors] == [line]  # one line, said once
        assert not any(r.exc_info for r in caplog.records), "a traceback was logged"
        assert banner(game) == [line.removesuffix(" (kept the running scene)")]
        assert names(game) == running

        mark = len(game.notes)
        write_atomically(path, good.encode())
        fixed = frames_until(game, "reloaded scene level.toml", mark)
        assert fixed.endswith("(the error is fixed)"), fixed
        assert banner(game) == []
        assert names(game) >= running
    finally:
        game.close()


def test_named_assets_come_from_the_schemas_marks(tmp_path: Path):
    text = (
        '[resources]\ntextures = ["textures/water.png"]\n\n'
        + LEVEL
        + textured("textures/rock.png")
        + ground("heightmaps/terrain.raw")
        + model("models/crate.glb")
    )
    path = tmp_path / "level.toml"
    path.write_text(text)
    scene = SceneLoader([ASSETS], [SHADERS]).load(path)
    found = [(a.kind, a.path, a.where) for a in named_assets(scene)]
    assert found == [
        ("cubemap", "cubemaps/sky", "entity 'sky': skybox.cubemap"),
        ("program", "terrain", "entity 'block': material.program"),
        ("texture", "textures/rock.png", "entity 'block': material.textures.u_diffuse"),
        ("texture", "textures/rock_normal.png", "entity 'block': material.textures.u_bump"),
        ("heightmap", "heightmaps/terrain.raw", "entity 'ground': mesh.source"),
        ("model", "models/crate.glb", "entity 'statue': model.source"),
        ("texture", "textures/water.png", "[resources] textures"),
    ]


def test_loading_the_named_assets_loads_a_models_textures(ctx, tmp_path: Path):
    from engine.resources.manager import ResourceManager

    path = tmp_path / "level.toml"
    path.write_text(LEVEL + LIGHT + model("models/crate.glb"))
    scene = SceneLoader([ASSETS], [SHADERS]).load(path)
    with ResourceManager(ctx, scene.finder(), [SHADERS]) as resources:
        assert load_named_assets(scene, resources) == 2  # the sky and the model (no program)
        assert resources.model_names() == ["models/crate.glb"]
        assert resources.texture_keys(), "the crate's own textures were not loaded"


def test_any_failure_while_loading_is_named_like_the_engines_own(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
):
    """A decoder's or the allocator's error (not the engine's) still names the scene file,
    the entity and the field, and refuses the scene with a SceneError."""
    from engine.errors import SceneError
    from engine.scene import assets

    def out_of_memory(resources: object, path: str) -> None:
        raise MemoryError()

    path = tmp_path / "level.toml"
    path.write_text(LEVEL + textured("textures/rock.png"))
    scene = SceneLoader([ASSETS], [SHADERS]).load(path)
    monkeypatch.setitem(assets.LOADERS, "program", lambda resources, name: None)
    monkeypatch.setitem(assets.LOADERS, "cubemap", lambda resources, name: None)
    monkeypatch.setitem(assets.LOADERS, "texture", out_of_memory)
    with pytest.raises(SceneError) as raised:
        load_named_assets(scene, None)  # type: ignore[arg-type]
    assert str(raised.value) == (
        f"{path}: entity 'block': material.textures.u_diffuse: texture 'textures/rock.png' "
        "does not load: MemoryError"
    )
