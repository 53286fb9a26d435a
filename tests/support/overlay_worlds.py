"""What the window's overlays show, as entities a still can hold: F1 help, F3 stats, a
shader error's banner and a game's HUD, with fixed values so their pictures are the same
every time.

The README's pictures (tools/make_screenshots.py) and the overlays' reference stills
(references.py) both use these.
"""

from __future__ import annotations

from engine.components import (
    Camera,
    FlyCamera,
    FrameStats,
    Name,
    OverlayState,
    ReloadErrors,
    ScreenImage,
    ScreenText,
)
from engine.controls import HELP_LINES
from engine.world import World


def help_overlay(world: World) -> None:
    """F1 pressed: the controls, over the frame."""
    world.create_entity(Name("still-help"), OverlayState(help=True, help_lines=list(HELP_LINES)))


def stats_overlay(world: World) -> None:
    """F3 as it looks while playing the demo: its passes in drawing order, its resources
    as the manager counts them after a frame, the fly camera the app adds; the timings
    are fixed numbers of the order a llvmpipe frame shows."""
    stats = FrameStats(
        fps=14.1,
        frame_ms=70.9,
        update_ms=0.4,
        passes=[
            ("1", "planar_reflection", True, 0.32, 14.0),
            ("2", "terrain", True, 0.61, 31.5),
            ("3", "skybox", True, 0.04, 3.1),
            ("4", "scene_depth", True, 0.03, 0.8),
            ("5", "water", True, 0.18, 17.9),
            ("", "overlays", True, 0.21, 1.2),
        ],
        entities=5,
        engine_entities=4,
        resources={
            "textures": {"count": 4, "bytes": 4_543_829},
            "cubemaps": {"count": 1, "bytes": 6_291_456},
            "meshes": {"count": 2, "bytes": 4_739_288},
            "vertex_arrays": {"count": 3, "bytes": 0},
            "programs": {"count": 9, "bytes": 0},
            "uniform_buffers": {"count": 1, "bytes": 12_304},
            "samplers": {"count": 1, "bytes": 0},
            "drawn_textures": {"count": 2, "bytes": 3_600_000},
        },
        draw_calls=5,
        batches=0,
        instances_drawn=0,
        instances_culled=0,
        scene_time=12.0,
        revision=1,
    )
    world.create_entity(Name("still-stats"), OverlayState(stats=True), stats)
    cameras = [entity for entity, _camera in world.query_component(Camera)]
    world.add_component(cameras[0], FlyCamera())  # the app flies the scene's camera


def error_banner(world: World) -> None:
    """The banner a broken shader save shows (the last good program keeps drawing)."""
    errors = ReloadErrors(
        messages=[
            "shaders/water.frag:41: error: 'reflection' : undeclared identifier",
            "shaders/water.frag:41: error: '*' : wrong operand types (float and vec3)",
        ],
        revision=1,
    )
    world.create_entity(Name("still-errors"), errors)


def hud(world: World) -> None:
    """A game's HUD over the demo: a score, a timer, an icon with its count, a wrapped
    centred prompt, in three colours, sized in points at the window's pixel ratio."""
    world.create_entity(
        Name("hud-score"), ScreenText("Score 12 480", offset=(12.0, 10.0), size=22.0)
    )
    world.create_entity(
        Name("hud-timer"),
        ScreenText("2:07", anchor="top_right", offset=(-12.0, 10.0), colour=(1.0, 0.85, 0.4, 1.0)),
    )
    world.create_entity(
        Name("hud-icon"),
        ScreenImage(
            "textures/crate.png", anchor="bottom_left", offset=(12.0, -12.0), size=(28, 28)
        ),
    )
    world.create_entity(
        Name("hud-crates"),
        ScreenText("× 3", anchor="bottom_left", offset=(46.0, -14.0), size=20.0),
    )
    prompt = "Press E to open the crate — or walk on, the lake is waiting"
    world.create_entity(
        Name("hud-prompt"),
        ScreenText(
            prompt,
            anchor="centre",
            offset=(0.0, 40.0),
            size=16.0,
            wrap=220.0,
            align="centre",
            colour=(0.75, 1.0, 0.75, 0.9),
        ),
    )
