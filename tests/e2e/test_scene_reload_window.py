"""Scene hot reload in the real window: save the scene file while ``play --scene`` runs and
the entities change in place, the camera staying where the player flew it; save a broken
file and the red banner names it over the running scene; fix it and the banner goes.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from PIL import Image

from tests.e2e.driver import REPO, play_args

SKY = 'skybox = { cubemap = "cubemaps/sky" }'
SUNSET = 'skybox = { cubemap = "cubemaps/sunset" }'


def keep(pixels: np.ndarray, path: Path) -> np.ndarray:
    Image.fromarray(pixels).save(path)
    return pixels


def sky_band(pixels: np.ndarray) -> np.ndarray:
    h = pixels.shape[0]
    return pixels[h // 20 : h // 6].astype(np.float64)


def red_banner(pixels: np.ndarray) -> float:
    bottom = pixels[-pixels.shape[0] // 5 :].astype(int)
    return float(((bottom[..., 0] > 140) & (bottom[..., 1] < 60) & (bottom[..., 2] < 60)).mean())


def test_saving_the_scene_updates_the_window_and_a_broken_save_keeps_it(
    launch, tmp_path: Path
) -> None:
    level = tmp_path / "level.toml"
    text = (REPO / "game" / "levels" / "demo.toml").read_text()
    assert SKY in text
    level.write_text(text)
    game = launch(*play_args("--scene", str(level), "--pitch", "12"))
    game.wait_for(r"^tarn: scene hot reload on")
    game.click()
    game.pause()
    game.hold("w", 0.5)
    moved = game.camera()
    before = keep(game.grab(), tmp_path / "before.png")
    blue = sky_band(before).mean(axis=(0, 1))
    assert blue[2] > blue[0], "the demo sky should be blue"

    mark = len(game.lines)
    level.write_text(text.replace(SKY, SUNSET))
    game.wait_for(r"^INFO reloaded scene level\.toml: 0 added, 0 removed, 1 updated", after=mark)
    after = game.camera()
    assert np.allclose(after.position, moved.position, atol=0.01), "the camera was moved back"
    assert (after.yaw, after.pitch) == (moved.yaw, moved.pitch)
    sunset = keep(game.grab(), tmp_path / "sunset.png")
    warm = sky_band(sunset).mean(axis=(0, 1))
    assert warm[0] > warm[2], "the window does not show the sunset sky"

    mark = len(game.lines)
    level.write_text(text.replace(SKY, SUNSET).replace("radius = 2056.0", "radius = "))
    game.wait_for(r"^ERROR .*\(kept the running scene\)", after=mark)
    game.camera()
    broken = keep(game.grab(), tmp_path / "broken.png")
    assert red_banner(broken) > 0.2, "no red error banner"
    assert sky_band(broken).mean(axis=(0, 1))[0] > sky_band(broken).mean(axis=(0, 1))[2]
    assert f"{level}:" in game.output() and "TOML syntax error" in game.output()

    mark = len(game.lines)
    level.write_text(text)
    game.wait_for(r"^INFO reloaded scene level\.toml", after=mark)
    game.camera()
    fixed = keep(game.grab(), tmp_path / "fixed.png")
    assert red_banner(fixed) < 0.01, "the banner stays after the fix"
    back = sky_band(fixed).mean(axis=(0, 1))
    assert back[2] > back[0]

    # A new kind of entity and a new pass in the order: the pipeline is rebuilt in place.
    x, y, z = moved.position
    ball = (
        f'\n[[entities]]\nname = "ball"\ntransform = {{ position = [{x}, {y + 60.0}, '
        f'{z - 700.0}], scale = [120.0, 120.0, 120.0] }}\nmesh = {{ kind = "sphere" }}\n'
        'material = { program = "reflective", cubemaps = { u_cube = "cubemaps/sunset" } }\n'
        "reflective = {}\n"
    )
    passes = (
        'passes = ["sun_shadows", "planar_reflection", "skybox", "terrain", "scene_depth", "water"]'
    )
    assert passes in text
    with_ball = text.replace(
        passes,
        'passes = ["sun_shadows", "planar_reflection", "skybox", "terrain", "reflective", '
        '"scene_depth", "water"]',
    )
    mark = len(game.lines)
    level.write_text(with_ball + ball)
    game.wait_for(r"^INFO reloaded scene level\.toml: 1 added, 0 removed, 0 updated", after=mark)
    game.camera()
    sphere = keep(game.grab(), tmp_path / "sphere.png").astype(np.float64)
    h, w = sphere.shape[:2]
    centre = (slice(h // 2 - 10, h // 2 + 10), slice(w // 2 - 10, w // 2 + 10))
    assert np.abs(sphere[centre] - fixed[centre].astype(np.float64)).mean() > 30
    ball_rgb = sphere[centre].mean(axis=(0, 1))
    sky_rgb = fixed[centre].astype(np.float64).mean(axis=(0, 1))
    # The ball mirrors the violet sunset (red and blue over green) where the plain frame
    # shows the day sky (green over red).
    assert ball_rgb[0] > ball_rgb[1] and ball_rgb[2] > ball_rgb[1], ball_rgb
    assert sky_rgb[1] > sky_rgb[0], sky_rgb

    game.key("q")
    assert game.wait_exit() == 0


LIGHT_SCENE = """\
[scene]
name = "sky"
passes = ["skybox"]

[[entities]]
name = "camera"
camera = { position = [0.0, 10.0, 0.0] }

[[entities]]
name = "sky"
skybox = { cubemap = "cubemaps/sky" }
"""
SKY_ONLY_ENTITY = """[[entities]]
name = "sky"
skybox = { cubemap = "cubemaps/sky" }
"""
BAD_SAVES = [
    ("x = " + "[" * 50_000 + "]" * 50_000, "nested more than 32 deep"),
    ('[[entities]]\nname = "a"\n' + "\n".join(f"k{i} = {i}" for i in range(20_000)), "20,000"),
    (LIGHT_SCENE.encode() + b"# caf\xe9\n", "found byte 0xe9"),
    ("", "the scene has no entities"),
    (LIGHT_SCENE.split("[[entities]]")[0] + SKY_ONLY_ENTITY, "no entity has an active camera"),
]


def test_hostile_saves_keep_the_game_running_on_the_last_good_scene(launch, tmp_path: Path):
    level = tmp_path / "level.toml"
    level.write_text(LIGHT_SCENE)
    game = launch("play", "--size", "320x180", "--no-vsync", "--scene", str(level))
    game.wait_for(r"^tarn: scene hot reload on")
    game.camera()  # the first key puts the help away
    good = keep(game.grab(), tmp_path / "good.png")
    for text, words in BAD_SAVES:
        mark = len(game.lines)
        if isinstance(text, bytes):
            level.write_bytes(text)
        else:
            level.write_text(text)
        index, _ = game.wait_for(rf"^ERROR {re.escape(str(level))}", after=mark)
        end, _ = game.wait_for(r"\(kept the running scene\)$", after=index)
        assert words in "\n".join(game.lines[index : end + 1]), game.output()
        game.camera()  # frames go on
        assert game.process.poll() is None
        shown = keep(game.grab(), tmp_path / "broken.png")
        assert red_banner(shown) > 0.05, "no red error banner"
        # The banner is left-aligned: the right edge still shows the running scene.
        edge = (slice(0, shown.shape[0] // 2), slice(-shown.shape[1] // 8, None))
        assert np.abs(shown[edge].astype(int) - good[edge]).mean() < 2, "the scene changed"
    mark = len(game.lines)
    level.write_text(LIGHT_SCENE.replace("10.0", "12.0"))
    game.wait_for(r"^INFO reloaded scene level\.toml: .*\(the error is fixed\)", after=mark)
    assert not [line for line in game.lines if "Traceback" in line], game.output()
