"""``python -m game pick``: what is drawn at one pixel of a scene, for debugging and tests.

The scene is loaded as ``render`` loads it (the same camera options, systems run once at
``--time``), then the pixel's ray is cast through :func:`engine.queries.pick`; nothing is
drawn. A headless GL context is still made, because the model system reads model files
through the resource manager.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import moderngl

from engine.clock import SceneClock
from engine.headless import create_headless_context
from engine.plugins import Plugins, discover_plugins
from engine.queries import Hit, RayMask, entity_label, pick
from engine.resources.manager import ResourceManager
from engine.scene import Scene
from engine.scene.runtime import require_camera
from engine.systems import install_scene_systems, run_systems_once
from engine.world import World
from game.still import DEFAULT_SCENE, StillOptions, setup_scene

CORNER = "0,0 = bottom-left"


@dataclass
class LoadedScene:
    """A scene's world with its resources, as a still would draw it (GL objects owned here)."""

    world: World
    resources: ResourceManager
    ctx: moderngl.Context
    scene: Scene
    plugins: Plugins


@contextmanager
def loaded_scene(options: StillOptions, plugins: Plugins | None = None) -> Iterator[LoadedScene]:
    """Load ``options.scene`` (the demo by default) and run its systems once; release all."""
    plugins = discover_plugins() if plugins is None else plugins
    ctx = create_headless_context()
    world = World()
    resources: ResourceManager | None = None
    try:
        loader = plugins.loader(options.asset_roots, options.shader_roots)
        scene = loader.load(options.scene or DEFAULT_SCENE)
        require_camera(scene, camera_given=bool(options.camera or options.camera_changes))
        finder = scene.finder()
        setup_scene(world, scene, finder, options)
        resources = ResourceManager(ctx, finder, plugins.with_shader_roots(options.shader_roots))
        opened = resources
        systems = install_scene_systems(world, lambda: opened, plugins.systems)
        run_systems_once(world, systems, SceneClock(time=options.time))
        yield LoadedScene(world, resources, ctx, scene, plugins)
    finally:
        if resources is not None:
            resources.close()
        world.delete()
        ctx.release()


def pick_report(options: StillOptions, x: int, y: int, mask: RayMask = RayMask.SOLID) -> str:
    """What ``pick`` prints: the entity at pixel (x, y), its point and normal, or the sky."""
    with loaded_scene(options) as loaded:
        hit = pick(loaded.world, x, y, options.size, mask, geometry=loaded.resources)
        label = None if hit is None else entity_label(loaded.world, hit.entity)
    return describe(x, y, options.size, hit, label)


def describe(x: int, y: int, size: tuple[int, int], hit: Hit | None, label: str | None) -> str:
    where = f"pixel {x},{y} of {size[0]}x{size[1]} ({CORNER})"
    if hit is None or label is None:
        return f"{where}: sky (the ray hits nothing before the camera's far plane)"
    px, py, pz = (float(v) for v in hit.point)
    nx, ny, nz = (float(v) for v in hit.normal)
    side = "" if hit.front else " (from behind)"
    return "\n".join(
        [
            f"{where}: {label} (entity {hit.entity}, {hit.kind}){side}",
            f"point    {px:.3f} {py:.3f} {pz:.3f}",
            f"normal   {nx:.4f} {ny:.4f} {nz:.4f}",
            f"distance {hit.distance:.3f}",
        ]
    )
