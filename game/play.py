"""``python -m game play``: the demo level in a window, or a still where there is no display."""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from engine.app import App, AppOptions
from engine.atomic_write import save_image
from engine.input_script import InputScript, ScreenshotsAt, ScriptPlayer
from engine.live_reload import HotReloadStep, SceneReloadStep
from engine.plugins import Plugins, discover_plugins
from engine.scene import Scene
from engine.scene.runtime import pass_order, require_camera, warn_undrawn
from engine.window import DisplayUnavailable, display_problem
from engine.world import World
from game import demo, paths
from game.still import DEFAULT_SCENE, StillOptions, apply_camera, render_still

log = logging.getLogger(__name__)

FALLBACK_STILL = Path("tarn-demo.png")


@dataclass
class PlayOptions:
    size: tuple[int, int] = (1280, 720)
    fullscreen: bool = False
    vsync: bool = True
    frames: int | None = None
    camera: demo.CameraStart | None = None  # None: the scene's own camera
    still_path: Path = FALLBACK_STILL
    hot_reload: bool = True  # watch shaders and textures; reload them while playing
    shader_roots: tuple[Path, ...] = (paths.SHADERS,)
    scene: Path | None = None  # None: game/levels/demo.toml; reloaded on save with hot_reload
    camera_changes: dict[str, Any] = field(default_factory=dict)  # camera fields to override
    msaa: int | None = None  # samples a pixel; None: the scene's antialiasing, else default
    input_script: Path | None = None  # timed input events, played at the script's fixed step
    screenshots_at: list[tuple[int, Path]] = field(default_factory=list)  # (frame, path)
    headless: bool = False  # no window (EGL); implied by a script where there is no display


def say(message: str) -> None:
    """What the player (or a test driving the game) should know, one line on stdout."""
    print(f"tarn: {message}", flush=True)


def build_world(options: PlayOptions, scene: Scene) -> World:
    """The level to play: the scene's entities, with the camera the options ask for."""
    world = World()
    scene.instantiate(world)
    apply_camera(world, options.camera, options.camera_changes)
    return world


def run_play(options: PlayOptions) -> int:
    """Play in a window; with no display, render a still instead and still exit 0."""
    problem = display_problem()
    headless = options.headless or (problem is not None and options.input_script is not None)
    if problem and not headless:
        return render_fallback(options, problem)
    script = InputScript.load(options.input_script) if options.input_script else None
    plugins = discover_plugins()
    loader = plugins.loader([paths.ASSETS], options.shader_roots)
    scene = loader.load(options.scene or DEFAULT_SCENE)
    require_camera(scene, camera_given=bool(options.camera or options.camera_changes))
    said: set[str] = set()  # what the undrawn-entity warnings said, once each
    warn_undrawn(scene, pass_order(scene, plugins.passes), plugins.passes, said)
    world = build_world(options, scene)
    app = App(
        world,
        scene.finder(),
        list(options.shader_roots),
        AppOptions(
            size=options.size,
            fullscreen=options.fullscreen,
            vsync=options.vsync,
            max_frames=options.frames,
            passes=scene.passes,
            msaa=options.msaa,
            headless=headless,
            fixed_dt=script.dt if script is not None else None,
            show_help=script is None,
        ),
        notify=say,
        plugins=plugins,
        scene=scene,
        loader=loader,
    )
    if script is not None:
        app.add_between_frames(ScriptPlayer(script, lambda: app.controls))
    if options.screenshots_at:
        app.add_between_frames(ScreenshotsAt(options.screenshots_at))
    reload_step = HotReloadStep() if options.hot_reload and not headless else None
    if reload_step is not None:
        app.add_between_frames(reload_step)
        app.add_between_frames(SceneReloadStep(scene, loader, plugins=plugins, said=said))
    try:
        return app.run()
    except DisplayUnavailable as exc:
        return render_fallback(options, str(exc), plugins)
    finally:
        if reload_step is not None:
            reload_step.close()
        world.delete()


def render_fallback(options: PlayOptions, reason: str, plugins: Plugins | None = None) -> int:
    say(f"no display ({reason}): rendering a still of the demo level instead of a window")
    image = render_still(
        StillOptions(
            size=options.size,
            camera=options.camera,
            camera_changes=options.camera_changes,
            scene=options.scene,
            shader_roots=options.shader_roots,
            msaa=options.msaa,
        ),
        plugins=plugins,
    )
    # Atomically, as render --out: a failure is a WriteError naming the whole path (the
    # player did not choose this file, so say where it is) and keeps any old still whole.
    written = save_image(image, options.still_path.absolute())
    say(f"wrote {written.resolve()} ({image.width}x{image.height})")
    return 0
