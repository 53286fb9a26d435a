"""Render one still frame of a scene headless, through EGL, and write it as a PNG."""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from engine.components import Camera, Material, ScreenImage, ScreenText, Skybox
from engine.errors import TarnError
from engine.gameplay.runner import fail_naming
from engine.headless import create_headless_context
from engine.plugins import Plugins, discover_plugins
from engine.render.gl_calls import load_raw_gl
from engine.render.pass_base import RenderPass, is_overlay
from engine.render.passes.collider_wireframes import ColliderWireframesPass
from engine.render.passes.light_radii import LightRadiiPass
from engine.render.pipeline import Pipeline
from engine.render.target import SceneTarget
from engine.renderer import fewer_samples_message, frame_samples
from engine.resources.finder import AssetFinder
from engine.scene import Scene
from engine.scene.runtime import build_pipeline, preload, require_camera, warn_undrawn
from engine.session import Session
from engine.world import World
from game import demo, paths

log = logging.getLogger(__name__)

DEFAULT_PASSES = ("sun_shadows", "planar_reflection", "skybox", "terrain", "scene_depth", "water")
# Debug views drawn by an overlay pass of their own, which a still adds when asked for.
VIEW_OVERLAYS: dict[str, type[RenderPass]] = {
    "light_radii": LightRadiiPass,
    "colliders": ColliderWireframesPass,
}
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
    ctx = create_headless_context()
    world = World()
    session = Session(world, plugins)
    target: SceneTarget | None = None
    scene: Scene | None = None
    try:
        if build is None:
            loader = plugins.loader(options.asset_roots, options.shader_roots)
            scene = loader.load(options.scene or DEFAULT_SCENE)
            require_camera(scene, camera_given=bool(options.camera or options.camera_changes))
            finder = scene.finder()
            pipeline = build_pipeline(scene, plugins.passes, overlays=options.overlays)
            warn_undrawn(scene, pipeline.names, plugins.passes)
            setup_scene(world, scene, finder, options)
            session.set_scene(scene)
        else:
            finder = AssetFinder(options.asset_roots)
            sky = demo.SKY
            if options.skybox_dir is not None:
                sky = mount_skybox(finder, options.skybox_dir)
            build(world, options, sky)
            pipeline = Pipeline.build(list(DEFAULT_PASSES), plugins.passes, options.overlays)
        if options.edit is not None:
            options.edit(world)
        pipeline = _still_pipeline(pipeline, options, plugins, world)
        # A still without a plugin's pass would be a wrong picture: that is an error
        # naming the pass and its plugin, where a window switches the pass off and plays on.
        pipeline.contain_failures = False
        loaded = scene
        session.open(
            ctx,
            finder,
            options.shader_roots,
            pipeline,
            fly_camera=False,
            prepare=None if loaded is None else lambda resources: preload(loaded, resources),
        )
        session.debug_view = options.debug_view
        # Every system once, as a frame of play would run them at --time (no input, no
        # fixed steps); one that raises fails the still, named.
        session.clock.time = options.time
        session.update(0.0, fail_naming)
        samples = frame_samples(ctx, world, options.msaa)
        fewer = fewer_samples_message(ctx, world, options.msaa)
        if fewer is not None:
            log.warning("%s", fewer)
        target = SceneTarget(ctx, options.size, samples, load_raw_gl(ctx))
        session.draw(target.framebuffer, options.size)
        target.resolve()  # the picture saved is the anti-aliased one, as on screen
        return target.read_image()
    finally:
        if target is not None:
            target.release()
        session.close()
        world.delete()
        ctx.release()


def _still_pipeline(
    pipeline: Pipeline, options: StillOptions, plugins: Plugins, world: World
) -> Pipeline:
    """The passes a still draws: ``--passes`` only, the overlay a debug view draws with
    (light radii, colliders), and the scene's HUD (part of its picture, as in the window)."""
    extra = []
    view_pass = VIEW_OVERLAYS.get(options.debug_view)
    if view_pass is not None and view_pass.name not in pipeline.names:
        # its lines are an overlay pass's, there with the window's overlays
        pipeline = Pipeline([*pipeline.passes, view_pass()])
        extra = [view_pass.name]
    if options.passes is not None:
        overlays = [p.name for p in pipeline.passes if is_overlay(p)]
        pipeline.only([*options.passes, *extra, *(overlays if options.overlays else [])])
    hud = plugins.passes.get("hud")
    if hud is not None and "hud" not in pipeline.names and _has_hud(world):
        # the other overlays are the window's and come with --overlays
        pipeline = Pipeline([*pipeline.passes, hud()])
    return pipeline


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
