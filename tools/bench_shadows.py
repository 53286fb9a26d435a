"""Benchmark the sun's shadows: what a frame costs with none, cached and redrawn every frame.

Scenes, in one process, each variant on its own renderer, the variants alternating frame
by frame so the shared machine's load falls on all alike; frames timed to ``ctx.finish()``:

- **demo** (the coded demo level: terrain, water with planar reflections, sky) at each
  ``--sizes``;
- **cubes N** (a ground plane and N lit cubes, all casting, N = 1, 10, 100 by default);
- **demo + still cube** and **demo + one mover** at the first size: the demo with one
  lit cube over the terrain, kept still or circling (issue 20: a mover's cascade copies
  its static depth and draws the cube alone on top, not the terrain again).

Variants: ``no sun`` (the scene's sun taken out: the picture before shadows existed),
``sun, no shadows`` (``shadows = false``), ``static`` (shadows, nothing moves, every map
kept after the first frames), ``redrawn`` (every cascade drawn every frame: what a moving
camera or a moving caster in every cascade costs), ``whole cascades`` (the rule before
static caster caching: a cascade a caster moved in is redrawn whole).

    python tools/bench_shadows.py [--sizes 640x360,1280x720] [--cubes 1,10,100]
                                  [--frames 10] [--runs 3] [--json out.json]

Every figure is the median frame over a run, then the median over ``--runs`` runs, in ms.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from engine.components import Camera, Material, Mesh, Name, Sun, Transform  # noqa: E402
from engine.headless import create_headless_context  # noqa: E402
from engine.render.pipeline import Pipeline  # noqa: E402
from engine.render.target import OffscreenTarget  # noqa: E402
from engine.renderer import Renderer  # noqa: E402
from engine.resources.finder import AssetFinder  # noqa: E402
from engine.resources.manager import ResourceManager  # noqa: E402
from engine.world import World  # noqa: E402
from game import demo, paths  # noqa: E402

DEMO_PASSES = ["sun_shadows", "planar_reflection", "skybox", "terrain", "scene_depth", "water"]
CUBE_PASSES = ["sun_shadows", "lit"]
VARIANTS = ("no sun", "sun, no shadows", "static", "redrawn", "whole cascades")
MOVER = "demo + one mover"


def cubes(world: World, count: int) -> None:
    """A ground plane and ``count`` cubes on a grid in view, under the default sun."""
    world.create_entity(
        Name("camera"), Camera(position=(0.0, 60.0, 120.0), pitch=-28.0, fov=50.0, far=2000.0)
    )
    world.create_entity(Name("sun"), Sun(shadow_distance=300.0))
    world.create_entity(
        Transform(rotation=(-90.0, 0.0, 0.0), scale=(200.0, 200.0, 1.0)),
        Mesh("quad"),
        Material("lit", colour=(0.6, 0.6, 0.6, 1.0)),
    )
    side = max(1, round(count**0.5))
    for i in range(count):
        x, z = (i % side - side / 2) * 8.0, (i // side - side / 2) * 8.0
        world.create_entity(
            Transform(position=(x, 2.0, z), scale=(2.0, 2.0, 2.0)),
            Mesh("cube"),
            Material("lit", colour=(0.8, 0.4, 0.3, 1.0)),
        )


def demo_with_cube(world: World) -> None:
    """The demo level and one lit cube in view over the terrain, named ``mover``."""
    demo.build_demo(world)
    world.create_entity(
        Name("mover"),
        Transform(position=(demo.EXTENT / 2.0, 380.0, demo.EXTENT - 400.0), scale=(20.0,) * 3),
        Mesh("cube"),
        Material("lit", colour=(0.8, 0.4, 0.3, 1.0)),
    )


def circle_mover(world: World, frame: int) -> None:
    """Move the ``mover`` cube along a circle, a little every frame, and spin it."""
    entity = world.entity_named("mover")
    assert entity is not None
    transform = world.component(entity, Transform)
    angle = frame * 0.1
    transform.position = (
        demo.EXTENT / 2.0 + 80.0 * np.sin(angle), 380.0, demo.EXTENT - 400.0 + 80.0 * np.cos(angle)
    )  # fmt: skip
    transform.rotation = (0.0, np.degrees(angle), 0.0)


def variant(world: World, name: str, renderer: Renderer) -> None:
    """Set ``world`` and ``renderer`` up as the variant ``name`` says."""
    for entity, sun in list(world.query_component(Sun)):
        if name == "no sun":
            world.delete_entity(entity)
        else:
            sun.shadows = name != "sun, no shadows"
    shadows = renderer.pipeline.get("sun_shadows")
    shadows.caching = name != "redrawn"  # type: ignore[attr-defined]
    shadows.static_caching = name != "whole cascades"  # type: ignore[attr-defined]


def measure(
    build: Callable[[World], None],
    passes: list[str],
    size: tuple[int, int],
    frames: int,
    step: Callable[[World, int], None] | None = None,
) -> dict[str, float]:
    """One run: every variant of the scene, alternating frame by frame; median ms each.
    ``step`` changes each world before each frame (a mover), inside the timing: it is
    the game's work, and tiny."""
    ctx = create_headless_context()
    made = []
    try:
        for name in VARIANTS:
            world = World()
            build(world)
            resources = ResourceManager(ctx, AssetFinder([paths.ASSETS]), [paths.SHADERS])
            renderer = Renderer(ctx, resources, Pipeline.build(passes))
            variant(world, name, renderer)
            target = OffscreenTarget(ctx, size)
            made.append((name, world, resources, renderer, target))
        times: dict[str, list[float]] = {name: [] for name in VARIANTS}
        for frame in range(frames + 3):  # three to warm up: compile, first maps, caches
            for name, world, _, renderer, target in made:
                start = time.perf_counter()
                if step is not None:
                    step(world, frame)
                renderer.draw(world, target.framebuffer, size, frame / 60.0)
                ctx.finish()
                if frame >= 3:
                    times[name].append((time.perf_counter() - start) * 1000.0)
        return {name: statistics.median(values) for name, values in times.items()}
    finally:
        for _, world, resources, renderer, target in made:
            target.release()
            renderer.release()
            resources.close()
            world.delete()
        ctx.release()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="640x360,1280x720")
    parser.add_argument("--cubes", default="1,10,100")
    parser.add_argument("--frames", type=int, default=10)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    sizes = [tuple(int(v) for v in s.split("x")) for s in args.sizes.split(",")]
    Step = Callable[[World, int], None] | None
    scenes: list[tuple[str, Callable[[World], None], list[str], tuple[int, int], Step]] = []
    for w, h in sizes:
        scenes.append((f"demo {w}x{h}", demo.build_demo, DEMO_PASSES, (w, h), None))
    mover_passes = [*DEMO_PASSES, "lit"]  # lit draws (and casts) the cube
    scenes.append(("demo + still cube", demo_with_cube, mover_passes, sizes[0], None))
    scenes.append((MOVER, demo_with_cube, mover_passes, sizes[0], circle_mover))
    for count in (int(c) for c in args.cubes.split(",")):
        scenes.append((f"cubes {count}", lambda world, n=count: cubes(world, n), CUBE_PASSES,
                       sizes[0], None))  # fmt: skip
    results: dict[str, dict[str, float]] = {}
    print(f"{'scene':<18}" + "".join(f"{v:>17}" for v in VARIANTS) + f"{'static/off':>12}")
    for label, build, passes, size, step in scenes:
        runs = [measure(build, passes, size, args.frames, step) for _ in range(args.runs)]
        figures = {v: statistics.median(r[v] for r in runs) for v in VARIANTS}
        results[label] = figures
        ratio = figures["static"] / figures["sun, no shadows"]
        row = "".join(f"{figures[v]:>14.1f} ms" for v in VARIANTS)
        print(f"{label:<18}{row}{ratio:>11.2f}x", flush=True)
    moving, still = results[MOVER]["static"], results["demo + still cube"]["static"]
    before = results[MOVER]["whole cascades"]
    print(f"one mover / still: {moving / still:.2f}x (whole cascades: {before / still:.2f}x)")
    if args.json is not None:
        args.json.write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
