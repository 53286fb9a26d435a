"""Benchmark scene loading: the demo scene to its first frame, and 10,000 prefab entities.

Prints a table and, with ``--json PATH``, writes the figures; every figure is the median
of ``--runs`` runs. Each first-frame run starts from nothing but the process (modules
imported, files in the OS cache): a fresh EGL context, a fresh resource manager, the
scene file read, checked and instantiated, its resources uploaded, the pipeline set up,
one frame drawn and waited for with ``ctx.finish()``.

    python tools/bench_scene.py [--runs 5] [--size 1280x720] [--entities 10000] [--json out.json]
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

from engine.clock import SceneClock  # noqa: E402
from engine.headless import create_headless_context  # noqa: E402
from engine.render.target import OffscreenTarget  # noqa: E402
from engine.renderer import Renderer  # noqa: E402
from engine.resources.manager import ResourceManager  # noqa: E402
from engine.scene import dumps_scene, load_scene, loads_scene, scene_from_world  # noqa: E402
from engine.scene.runtime import build_pipeline, preload  # noqa: E402
from engine.systems import WaterFlowSystem  # noqa: E402
from engine.world import World  # noqa: E402
from game import paths  # noqa: E402

DEMO = paths.ROOT / "game" / "levels" / "demo.toml"
TARGETS_MS = {"first_frame_total": 1500.0, "prefab_total": 1000.0}

PREFAB_HEADER = """
[scene]
name = "crowd"
passes = ["skybox", "terrain", "reflective", "water"]

[prefabs.column]
transform = { scale = [14.0, 70.0, 14.0] }
mesh = { kind = "cube" }
material = { program = "reflective", cubemaps = { u_cube = "cubemaps/sky" } }
reflective = { tint = [1.0, 0.86, 0.62] }

[prefabs.lamp]
light = { radius = 520.0 }
"""


def first_frame(size: tuple[int, int]) -> dict[str, float]:
    """Milliseconds of each phase from reading demo.toml to a finished first frame."""
    marks = [("start", time.perf_counter())]

    def mark(name: str) -> None:
        marks.append((name, time.perf_counter()))

    ctx = create_headless_context()
    mark("context")
    world = World()
    resources = renderer = target = None
    try:
        scene = load_scene(DEMO, asset_roots=[paths.ASSETS], shader_roots=[paths.SHADERS])
        mark("load_and_check")
        scene.instantiate(world)
        world.add_processor(WaterFlowSystem())
        mark("instantiate")
        resources = ResourceManager(ctx, scene.finder(), [paths.SHADERS])
        preload(scene, resources)
        mark("preload_resources")
        renderer = Renderer(ctx, resources, build_pipeline(scene))
        target = OffscreenTarget(ctx, size)
        mark("pipeline_setup")
        world.process(SceneClock())
        renderer.draw(world, target.framebuffer, size, 0.0)  # uploads the terrain mesh
        ctx.finish()
        mark("first_draw")
    finally:
        if target is not None:
            target.release()
        if renderer is not None:
            renderer.release()
        if resources is not None:
            resources.close()
        world.delete()
        ctx.release()
    phases = {name: (t - marks[i][1]) * 1e3 for i, (name, t) in enumerate(marks[1:])}
    phases["first_frame_total"] = (marks[-1][1] - marks[1][1]) * 1e3  # after the context
    phases["with_context_total"] = (marks[-1][1] - marks[0][1]) * 1e3
    return phases


def prefab_document(count: int) -> str:
    """A scene of ``count`` entities, each a prefab instance with its own position."""
    lines = [PREFAB_HEADER]
    for i in range(count):
        prefab = "lamp" if i % 10 == 0 else "column"
        x, z = (i % 100) * 40.0, (i // 100) * 40.0
        if prefab == "lamp":
            body = f"light = {{ position = [{x}, 250.0, {z}] }}"
        else:
            body = f"transform = {{ position = [{x}, 200.0, {z}] }}"
        lines.append(f'[[entities]]\nname = "e{i}"\nprefab = "{prefab}"\n{body}\n')
    return "\n".join(lines)


def prefab_entities(text: str) -> dict[str, float]:
    """Parse + check, then instantiate into a world; saving it back, for information."""
    start = time.perf_counter()
    scene = loads_scene(
        text,
        path=DEMO,  # paths resolve as for a file in game/levels
        asset_roots=[paths.ASSETS],
        shader_roots=[paths.SHADERS],
    )
    loaded = time.perf_counter()
    world = World()
    try:
        scene.instantiate(world)
        made = time.perf_counter()
        count = len(world.entities())
        dumps_scene(scene_from_world(world, like=scene))
        saved = time.perf_counter()
    finally:
        world.delete()
    return {
        "parse_and_check": (loaded - start) * 1e3,
        "instantiate": (made - loaded) * 1e3,
        "prefab_total": (made - start) * 1e3,
        "save_info": (saved - made) * 1e3,
        "entities": float(count),
    }


def medians(run: Callable[[], dict[str, float]], runs: int) -> dict[str, float]:
    results = [run() for _ in range(runs)]
    return {key: statistics.median(r[key] for r in results) for key in results[0]}


def print_table(title: str, figures: dict[str, float], unit: str = "ms") -> None:
    print(f"\n{title}")
    print(f"  {'phase':<22} {'median':>10}  target")
    for key, value in figures.items():
        if key == "entities":
            print(f"  {'entities':<22} {int(value):>10}")
            continue
        target = TARGETS_MS.get(key)
        verdict = ""
        if target is not None:
            verdict = f"< {target:.0f} {unit}  {'ok' if value < target else 'MISSED'}"
        print(f"  {key:<22} {value:>8.1f} {unit}  {verdict}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--size", default="1280x720")
    parser.add_argument("--entities", type=int, default=10_000)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    width, height = (int(v) for v in args.size.lower().split("x"))

    first = medians(lambda: first_frame((width, height)), args.runs)
    text = prefab_document(args.entities)
    crowd = medians(lambda: prefab_entities(text), args.runs)
    print(f"median of {args.runs} runs; headless EGL at {width}x{height}")
    print_table("demo.toml to its first rendered frame", first)
    print_table(f"{args.entities} entities from prefabs through the scene loader", crowd)
    if args.json:
        result = {
            "runs": args.runs,
            "size": [width, height],
            "first_frame_ms": first,
            "prefab_entities_ms": crowd,
            "targets_ms": TARGETS_MS,
        }
        args.json.write_text(json.dumps(result, indent=2))
        print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
