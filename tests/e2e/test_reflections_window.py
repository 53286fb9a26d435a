"""Reflections and anti-aliasing in a real window (GLX under Xvfb): the probe's faces are
copied into its cube map there as headless, M switches MSAA, and F12 saves the resolved
frame that is on screen."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from game.demo import CameraStart
from game.still import StillOptions, render_still
from tests.e2e.driver import REPO, SIZE, load_rgb, mean_abs_diff

GALLERY = REPO / "game" / "levels" / "gallery.toml"
VIEW = ("--camera-pos", "1820,330,3700", "--yaw", "10", "--pitch", "-8", "--fov", "45")


def gallery_args(*extra: str) -> list[str]:
    return ["play", "--scene", str(GALLERY), "--size", f"{SIZE[0]}x{SIZE[1]}", "--no-vsync",
            *VIEW, *extra]  # fmt: skip


def test_the_gallery_in_a_window_is_the_headless_still_with_msaa(launch, tmp_path: Path):
    """The window draws the chrome sphere's probe, the lake's mirrored view and 4x MSAA
    as the headless still does; F12 saves exactly what is on screen; M turns MSAA off."""
    game = launch(*gallery_args("--msaa", "4"))
    game.click()
    game.pause()
    time = game.paused_time()
    mark = len(game.lines)
    game.key("F12")
    _, found = game.wait_for(r"screenshot saved to (\S+)", after=mark)
    game.camera()
    on_screen = game.grab()
    saved = load_rgb(Path(found.group(1)))
    np.testing.assert_array_equal(saved, on_screen)

    start = CameraStart((1820.0, 330.0, 3700.0), 10.0, -8.0, 45.0)
    still = np.asarray(
        render_still(StillOptions(size=SIZE, camera=start, time=time, scene=GALLERY, msaa=4)),
        dtype=np.uint8,
    )
    assert mean_abs_diff(on_screen, still) < 3.0, "the window draws what the still does"
    plain = np.asarray(
        render_still(StillOptions(size=SIZE, camera=start, time=time, scene=GALLERY, msaa=1)),
        dtype=np.uint8,
    )

    mark = len(game.lines)
    game.key("m")
    game.wait_for(r"anti-aliasing off", after=mark)
    game.camera()
    off = game.grab()
    assert mean_abs_diff(off, plain) < mean_abs_diff(off, still), "now the 1x picture"
    mark = len(game.lines)
    game.key("m")
    game.wait_for(r"anti-aliasing 4x MSAA", after=mark)
    # The window's context reaches the raw GL calls too: the probe's faces and the depth
    # copy go the fast way, not through moderngl's fallbacks.
    assert "raw GL calls unavailable" not in game.output()


def test_switching_the_planar_reflection_off_at_run_time(launch):
    """Key 1 is the demo's first pass, the lakes' mirrored view: off, the lakes show
    their cube map; on again, the hills come back."""
    game = launch("play", "--size", f"{SIZE[0]}x{SIZE[1]}", "--no-vsync",
                  "--camera-pos", "3376,150,2700", "--pitch", "-6")  # fmt: skip
    game.click()
    game.pause()
    game.camera()
    mirrored = game.grab()
    mark = len(game.lines)
    game.key("2")  # 1 is the sun's shadow maps, drawn before the reflections
    game.wait_for(r"pass 2 planar_reflection off", after=mark)
    game.camera()
    cube_only = game.grab()
    assert mean_abs_diff(mirrored, cube_only) > 2.0
    mark = len(game.lines)
    game.key("2")
    game.wait_for(r"pass 2 planar_reflection on", after=mark)
    game.camera()
    np.testing.assert_array_equal(game.grab(), mirrored)
