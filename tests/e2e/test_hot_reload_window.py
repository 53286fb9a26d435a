"""Hot reload in the real window: edit the sky shader on disk while ``python -m game play``
runs, and see the window change; break it and see the red banner over the last good
picture; fix it and see the banner go.
"""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import numpy as np
from PIL import Image

from tests.e2e.driver import play_args

REPO = Path(__file__).resolve().parents[2]
MAGENTA = (255, 0, 255)
SOLID_SKY = (
    "#version 330 core\nout vec4 f_colour;\n"
    "void main() {\n    f_colour = vec4(1.0, 0.0, 1.0, 1.0);\n}\n"
)
BROKEN_SKY = "#version 330 core\nout vec4 f_colour;\nvoid main() {\n    f_colour = ;\n}\n"


def sky_band(pixels: np.ndarray) -> np.ndarray:
    """A band near the top of the window: sky when looking up a little."""
    h = pixels.shape[0]
    return pixels[h // 20 : h // 6]


def share_of(pixels: np.ndarray, rgb: tuple[int, int, int], tolerance: int = 8) -> float:
    return float(np.all(np.abs(pixels.astype(int) - rgb) <= tolerance, axis=-1).mean())


def keep(pixels: np.ndarray, path: Path) -> np.ndarray:
    """Save a grab beside the test's files, to look at when an assertion fails."""
    Image.fromarray(pixels).save(path)
    return pixels


def red_banner(pixels: np.ndarray) -> float:
    """Share of the bottom fifth that is the banner's red (strong red, little else)."""
    bottom = pixels[-pixels.shape[0] // 5 :].astype(int)
    red = (bottom[..., 0] > 140) & (bottom[..., 1] < 60) & (bottom[..., 2] < 60)
    return float(red.mean())


def test_editing_the_sky_shader_changes_the_window(launch, tmp_path: Path) -> None:
    shaders = tmp_path / "shaders"
    shutil.copytree(REPO / "shaders", shaders)
    sky_frag = shaders / "skybox.frag"
    game = launch(*play_args("--shaders", str(shaders), "--pitch", "12"))
    game.wait_for(r"^tarn: hot reload on")
    game.pause()
    game.camera()  # a frame barrier: the picture on screen is a settled one
    before = keep(game.grab(), tmp_path / "before.png")
    assert share_of(sky_band(before), MAGENTA) < 0.01

    mark = len(game.lines)
    sky_frag.write_text(SOLID_SKY)
    game.wait_for(r"^INFO reloaded program:skybox", after=mark)
    game.camera()
    solid = keep(game.grab(), tmp_path / "solid.png")
    assert share_of(sky_band(solid), MAGENTA) > 0.95, "the window does not show the new sky"
    bottom = slice(-solid.shape[0] // 8, None)
    assert share_of(solid[bottom], MAGENTA) < 0.5  # terrain and water still drawn over it

    mark = len(game.lines)
    sky_frag.write_text(BROKEN_SKY)
    game.wait_for(r"^ERROR .*\(kept the last good program:skybox\)", after=mark)
    game.camera()
    broken = keep(game.grab(), tmp_path / "broken.png")
    assert share_of(sky_band(broken), MAGENTA) > 0.95, "the last good sky must stay"
    assert red_banner(broken) > 0.2, "no red error banner"
    assert "skybox.frag:4:" in game.output()  # the log names the file and line

    mark = len(game.lines)
    sky_frag.write_text((REPO / "shaders" / "skybox.frag").read_text())
    game.wait_for(r"^INFO reloaded program:skybox .*\(error cleared\)", after=mark)
    game.camera()
    fixed = keep(game.grab(), tmp_path / "fixed.png")
    assert red_banner(fixed) < 0.01, "the banner stays after the fix"
    assert np.abs(sky_band(fixed).astype(int) - sky_band(before)).mean() < 2.0

    game.key("q")
    assert game.wait_exit() == 0


def test_no_hot_reload_leaves_the_window_alone(launch, tmp_path: Path) -> None:
    shaders = tmp_path / "shaders"
    shutil.copytree(REPO / "shaders", shaders)
    game = launch(*play_args("--shaders", str(shaders), "--no-hot-reload", "--pitch", "12"))
    game.pause()
    game.camera()
    (shaders / "skybox.frag").write_text(SOLID_SKY)
    time.sleep(0.5)  # ten times the debounce
    game.camera()
    assert share_of(sky_band(game.grab()), MAGENTA) < 0.01
    assert not any("hot reload" in line for line in game.lines)
    game.key("q")
    assert game.wait_exit() == 0


def test_saving_a_heightmap_while_playing_reshapes_the_terrain(launch, tmp_path: Path) -> None:
    """A broken save keeps the last good terrain (one line naming the file, the banner);
    a good one replaces it; the game plays on throughout."""
    from tools.hostile_files import scene_with

    terrain = tmp_path / "hills.raw"
    shutil.copy(REPO / "assets" / "heightmaps" / "terrain.raw", terrain)
    scene = scene_with(tmp_path, heightmap="hills.raw")
    game = launch(
        "play", "--size", "320x180", "--no-vsync", "--scene", str(scene),
        "--camera-pos", "2056,500,4000", "--yaw", "0", "--pitch", "-10",
    )  # fmt: skip
    game.wait_for(r"^tarn: hot reload on")
    game.camera()
    before = keep(game.grab(), tmp_path / "before.png")

    mark = len(game.lines)
    terrain.write_bytes(terrain.read_bytes()[:1000])
    index, _ = game.wait_for(r"hills\.raw: a \.raw heightmap must hold N\*N bytes", after=mark)
    game.camera()
    broken = keep(game.grab(), tmp_path / "broken.png")
    assert red_banner(broken) > 0.01, "the banner names the file"
    top = slice(0, broken.shape[0] // 3)  # above the banner: the same hills
    assert np.abs(broken[top].astype(int) - before[top].astype(int)).mean() < 2

    mark = len(game.lines)
    terrain.write_bytes(bytes(64 * 64))  # flat: the hills go
    game.wait_for(r"reloaded heightmap:hills\.raw", after=mark)
    game.camera()
    flat = keep(game.grab(), tmp_path / "flat.png")
    assert np.abs(flat.astype(int) - before.astype(int)).mean() > 2
    assert red_banner(flat) < 0.01
    assert game.process.poll() is None
    assert not [line for line in game.lines if "Traceback" in line], game.output()
    game.key("q")
    assert game.wait_exit() == 0, game.output()
