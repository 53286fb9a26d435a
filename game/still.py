"""Render one still frame of a scene headless, through EGL, and write it as a PNG."""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from engine.clock import SceneClock
from engine.headless import create_headless_context
from engine.render.pipeline import Pipeline
from engine.render.target import OffscreenTarget
from engine.renderer import Renderer
from engine.resources.finder import AssetFinder
from engine.resources.manager import ResourceManager
from engine.systems import WaterFlowSystem
from engine.world import World
from game import demo, paths

log = logging.getLogger(__name__)

DEFAULT_PASSES = ("skybox", "terrain", "water")


@dataclass
class StillOptions:
    size: tuple[int, int] = (1280, 720)
    camera: demo.CameraStart = field(default_factory=demo.CameraStart)
    time: float = 0.0
    passes: Sequence[str] | None = None  # None: all of the pipeline's passes
    skybox_dir: Path | None = None
    asset_roots: Sequence[Path] = (paths.ASSETS,)
    shader_roots: Sequence[Path] = (paths.SHADERS,)


def render_still(
    options: StillOptions, build: Callable[[World, StillOptions, str], None] | None = None
):
    """Render one frame and return it as a PIL image; every GL object is released."""
    ctx = create_headless_context()
    world = World()
    resources: ResourceManager | None = None
    renderer: Renderer | None = None
    target: OffscreenTarget | None = None
    try:
        finder = AssetFinder(options.asset_roots)
        sky = demo.SKY
        if options.skybox_dir is not None:
            sky = finder.mount("skybox", options.skybox_dir)
        (build or _build_demo)(world, options, sky)
        resources = ResourceManager(ctx, finder, options.shader_roots)
        pipeline = Pipeline.from_names(list(DEFAULT_PASSES))
        if options.passes is not None:
            pipeline.only(options.passes)
        renderer = Renderer(ctx, resources, pipeline)
        clock = SceneClock(time=options.time)
        world.add_processor(WaterFlowSystem())
        world.process(clock)
        target = OffscreenTarget(ctx, options.size)
        renderer.draw(world, target.framebuffer, options.size, clock.time)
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


def _build_demo(world: World, options: StillOptions, sky: str) -> None:
    demo.build_demo(world, options.camera, sky=sky)
