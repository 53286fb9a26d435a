"""Render one still frame of a scene headless, through EGL, and write it as a PNG."""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from engine.clock import SceneClock
from engine.components import Camera, Material, ScreenImage, ScreenText, Skybox
from engine.errors import TarnError
from engine.gameplay.commands import Commands
from engine.gameplay.context import FrameContext
from engine.gameplay.events import Events
from engine.gameplay.ground import WorldGround
from engine.gameplay.runner import SystemRunner, fail_naming
from engine.headless import create_headless_context
from engine.input import InputState
from engine.plugins import Plugins, discover_plugins
from engine.render.gl_calls import load_raw_gl
from engine.render.pass_base import is_overlay
from engine.render.passes.light_radii import LightRadiiPass
from engine.render.pipeline import Pipeline
from engine.render.target import SceneTarget
from engine.renderer import Renderer, fewer_samples_message, frame_samples
from engine.resources.finder import AssetFinder
from engine.resources.manager import ResourceManager
from engine.scene import Scene
from engine.scene.runtime import build_pipeline, preload, require_camera, warn_undrawn
from engine.systems import engine_system_classes, install_scene_systems
from engine.world import World
from game import demo, paths

log = logging.getLogger(__name__)

DEFAULT_PASSES = ("sun_shadows", "planar_reflection", "skybox", "terrain", "scene_depth", "water")
DEFAULT_SCENE = Path(__file__).resolve().parent / "levels" / "demo.toml"


@dataclass
class StillOptions:
    """What to render. ``scene`` None is the demo level; ``camera`` None keeps the scene's
    camera, and ``camera_changes`` (position, yaw, pitch, fov) changes just those fields."""

    size: tuple[int, int] = (1280, 720)
    camera: demo.CameraStart | None = None
    time: float = 0.0
    passes: Sequence[str] | None = None  # None: all of the pipeline's passes
    skybox_dir: Path | None = None
    asset_roots: Sequence[Path] = (paths.ASSETS,)
    shader_roots: Sequence[Path] = (paths.SHADERS,)
    scene: Path | None = None
    camera_changes: dict[str, Any] = field(default_factory=dict)
    msaa: int | None = None  # samples a pixel; None: the scene's antialiasing, else default
    edit: Callable[[World], None] | None = None  # changes to the world before the frame
    debug_view: str = "lit"  # engine.render.debug_views.DEBUG_VIEWS
    overlays: bool = False  # the window's overlay passes too (help, stats, error banner)


def render_still(
    options: StillOptions,
    build: Callable[[World, StillOptions, str], None] | None = None,
    plugins: Plugins | None = None,
):
    """Render one frame and return it as a PIL image; every GL object is released.

    Every installed system runs once with the clock at ``options.time``, so the still
    shows what a playing game shows at that time.
    """
    plugins = discover_plugins() if plugins is None else plugins
    shader_roots = plugins.with_shader_roots(options.shader_roots)
    ctx = create_headless_context()
    world = World()
    resources: ResourceManager | None = None
    renderer: Renderer | None = None
    target: SceneTarget | None = None
    listed: list[str] | None = None  # the scene's [scene] systems
    try:
        if build is None:
            loader = plugins.loader(options.asset_roots, options.shader_roots)
            scene = loader.load(options.scene or DEFAULT_SCENE)
            listed = scene.systems
            require_camera(scene, camera_given=bool(options.camera or options.camera_changes))
            finder = scene.finder()
            pipeline = build_pipeline(scene, plugins.passes, overlays=options.overlays)
            warn_undrawn(scene, pipeline.names, plugins.passes)
            setup_scene(world, scene, finder, options)
            resources = ResourceManager(ctx, finder, shader_roots)
            preload(scene, resources)
        else:
            finder = AssetFinder(options.asset_roots)
            sky = demo.SKY
            if options.skybox_dir is not None:
                sky = mount_skybox(finder, options.skybox_dir)
            build(world, options, sky)
            resources = ResourceManager(ctx, finder, shader_roots)
            pipeline = Pipeline.build(list(DEFAULT_PASSES), plugins.passes, options.overlays)
        extra = []
        if options.debug_view == "light_radii" and "light_radii" not in pipeline.names:
            # its circles are an overlay pass's, there with the window's overlays
            pipeline = Pipeline([*pipeline.passes, LightRadiiPass()])
            extra = ["light_radii"]
        if options.passes is not None:
            overlays = [p.name for p in pipeline.passes if is_overlay(p)]
            pipeline.only([*options.passes, *extra, *(overlays if options.overlays else [])])
        if options.edit is not None:
            options.edit(world)
        hud = plugins.passes.get("hud")
        if hud is not None and "hud" not in pipeline.names and _has_hud(world):
            # A scene's HUD (its text and image entities) is part of its picture, as in
            # the window; the other overlays are the window's and come with --overlays.
            pipeline = Pipeline([*pipeline.passes, hud()])
        renderer = Renderer(ctx, resources, pipeline)
        renderer.debug_view = options.debug_view
        clock = SceneClock(time=options.time)
        install_scene_systems(world, lambda: resources, plugins.systems)
        run_systems(world, resources, plugins, clock, listed)
        samples = frame_samples(ctx, world, options.msaa)
        fewer = fewer_samples_message(ctx, world, options.msaa)
        if fewer is not None:
            log.warning("%s", fewer)
        target = SceneTarget(ctx, options.size, samples, load_raw_gl(ctx))
        renderer.draw(world, target.framebuffer, options.size, clock.time)
        target.resolve()  # the picture saved is the anti-aliased one, as on screen
        return target.read_image()
    finally:
        if target is not None:
            target.release()
        if renderer is not None:
            renderer.release()
        if resources is not None:
            resources.close()
        world.delete()
        ctx.release()


def run_systems(
    world: World,
    resources: ResourceManager,
    plugins: Plugins,
    clock: SceneClock,
    listed: Sequence[str] | None,
) -> None:
    """Every system the scene runs, once, as a frame of play would run them at
    ``clock.time`` (no input, no fixed steps); one that raises fails the still, named."""
    runner = SystemRunner(
        world,
        names={cls: name for name, cls in plugins.systems.items()},
        listed=listed or (),
        engine_owned=engine_system_classes(),
        schema=plugins.schema,
    )
    commands = Commands(world)
    ctx = FrameContext(world, clock, InputState(), commands, Events())
    ctx.ground = WorldGround(world, resources.heightmap)
    ctx.ground.refresh()
    runner.run(ctx, fail_naming)


def _has_hud(world: World) -> bool:
    return bool(world.component_list(ScreenText) or world.component_list(ScreenImage))


def setup_scene(world: World, scene: Scene, finder: AssetFinder, options: StillOptions) -> None:
    """Make the scene's entities, then apply the options' sky and camera changes."""
    scene.instantiate(world)
    if options.skybox_dir is not None:
        swap_sky(world, mount_skybox(finder, options.skybox_dir))
    apply_camera(world, options.camera, options.camera_changes)


def mount_skybox(finder: AssetFinder, folder: Path) -> str:
    """The ``--skybox`` folder as a cube-map name; a missing folder is named as such."""
    if not folder.exists():
        raise TarnError(f"--skybox {folder}: folder not found")
    if not folder.is_dir():
        raise TarnError(f"--skybox {folder}: not a folder (give the folder holding the faces)")
    return finder.mount("skybox", folder)


def apply_camera(
    world: World, camera: demo.CameraStart | None, changes: dict[str, Any] | None = None
) -> None:
    """Put the scene's active camera where ``camera`` says, then apply ``changes``.

    ``changes`` holds any of position, yaw, pitch and fov (what the command line gave);
    a scene with no camera gets one.
    """
    wanted = dict(changes or {})
    if camera is not None:
        start = {"position": camera.position, "yaw": camera.yaw, "pitch": camera.pitch}
        wanted = {**start, "fov": camera.fov, **wanted}
    if not wanted:
        return
    active = next((c for _, c in world.query_component(Camera) if c.active), None)
    if active is None:  # a scene with no camera: the options give the whole view
        active = Camera()
        world.create_entity(active)
    change_camera(active, wanted)


def swap_sky(world: World, sky: str) -> None:
    """Show ``sky`` as the background and wherever the old sky was reflected.

    Cube maps other than the background's (a mirror's own) are left as they are.
    """
    old = {skybox.cubemap for _, skybox in world.query_component(Skybox)}
    for _, skybox in world.query_component(Skybox):
        skybox.cubemap = sky
    for _, material in world.query_component(Material):
        material.cubemaps = {k: sky if v in old else v for k, v in material.cubemaps.items()}


def change_camera(camera: Camera, changes: dict[str, Any]) -> None:
    for key, value in changes.items():
        if key == "position":
            camera.position = np.array(value, dtype=np.float32).reshape(3)
        else:
            setattr(camera, key, float(value))
