"""Benchmark raycasts: milliseconds per call of ``raycast_many`` for 1, 100 and 10,000 rays.

Prints a table and, with ``--json PATH``, writes the figures; each is the median of
``--runs`` timed calls (after one untimed call that builds the caches), in one process:

- the demo terrain (257 x 257 heightmap, 131,072 triangles): rays from 400 units up over
  the map in random downward directions (most hit, some leave the map);
- 1,000, 10,000 and 100,000 cube entities on a grid 4 units apart (10x and 100x the
  first), rays from above the field in random downward directions (all hit a cube);
- for the cubes, what the first ray after 10% of them moved costs (the world boxes are
  recomputed and the tree refitted; the row before it times the moving alone), the first
  call after they were made (gathering the entities and building every tree), and a
  hand-written numpy baseline: one ray's bounding-sphere
  test against every instance in one pass, the approach whose cost grows with the
  entity count (it finds candidates only, no exact hit).

    python tools/bench_raycast.py [--runs 7] [--json out.json] [--quick]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from engine.components import Material, Mesh, Terrain, Transform  # noqa: E402
from engine.queries import FileGeometry, raycast_many  # noqa: E402
from engine.resources.finder import AssetFinder  # noqa: E402
from engine.world import World  # noqa: E402
from game import paths  # noqa: E402

RAY_COUNTS = (1, 100, 10_000)
CUBE_COUNTS = (1_000, 10_000, 100_000)
SPACING = 4.0


def median_ms(call: Callable[[], object], runs: int) -> float:
    call()  # caches warm
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return statistics.median(times) * 1e3


def downward_rays(
    rng: np.random.Generator, count: int, low: np.ndarray, high: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    origins = rng.uniform(low, high, (count, 3))
    directions = rng.normal(size=(count, 3))
    directions[:, 1] = -np.abs(directions[:, 1]) - 0.2
    return origins, directions


def bench_terrain(runs: int, rays: tuple[int, ...]) -> dict[str, float]:
    world = World()
    try:
        source = FileGeometry(AssetFinder([paths.ASSETS]))
        mesh = Mesh(
            "heightmap", "heightmaps/terrain.raw", {"cell_size": 16.0, "height_scale": 1.25}
        )
        world.create_entity(Transform(), mesh, Material("terrain"), Terrain())
        rng = np.random.default_rng(1)
        out = {}
        for count in rays:
            o, d = downward_rays(rng, count, np.array([0, 400, 0]), np.array([4096, 400, 4096]))
            out[f"{count}"] = median_ms(
                lambda o=o, d=d: raycast_many(world, o, d, geometry=source), runs
            )
            hits = raycast_many(world, o, d, geometry=source)
            out[f"{count} hit"] = float(hits.hit.mean())
        return out
    finally:
        world.delete()


def cube_world(count: int) -> tuple[World, list[Transform], float]:
    world = World()
    side = int(np.ceil(np.sqrt(count)))
    transforms = []
    for k in range(count):
        t = Transform(position=(SPACING * (k % side), 0.0, SPACING * (k // side)))
        transforms.append(t)
        world.create_entity(t, Mesh("cube"), Material("lit"))
    return world, transforms, side * SPACING


def bench_cubes(count: int, runs: int, rays: tuple[int, ...]) -> dict[str, float]:
    world, transforms, extent = cube_world(count)
    try:
        rng = np.random.default_rng(2)
        out: dict[str, float] = {}
        start = time.perf_counter()
        raycast_many(world, np.array([[0.0, 10.0, 0.0]]), np.array([[0.0, -1.0, 0.0]]))
        out["first call (build)"] = (time.perf_counter() - start) * 1e3
        for n in rays:
            o, d = downward_rays(rng, n, np.array([0, 20, 0]), np.array([extent, 60, extent]))
            out[f"{n}"] = median_ms(lambda o=o, d=d: raycast_many(world, o, d), runs)
            out[f"{n} hit"] = float(raycast_many(world, o, d).hit.mean())
        moving = transforms[::10]
        one_o, one_d = np.array([[1.0, 10.0, 1.0]]), np.array([[0.0, -1.0, 0.0]])

        def move() -> None:
            for t in moving:
                t.position[1] += 0.001

        def moved() -> None:
            move()
            raycast_many(world, one_o, one_d)

        out["moving 10% (Python, no ray)"] = median_ms(move, runs)
        out["1 after 10% moved (move included)"] = median_ms(moved, runs)
        out["baseline: 1 ray, spheres of all"] = median_ms(
            lambda: sphere_baseline(world, one_o[0], one_d[0]), runs
        )
        return out
    finally:
        world.delete()


def sphere_baseline(world: World, origin: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """The naive broad phase: every instance's bounding sphere against the ray, in numpy."""
    store = world.transforms
    centres = store.world_rows[:, :, 3].astype(np.float64)
    radius = np.sqrt(3.0) * store.scale_bound
    to_centre = centres - origin
    along = to_centre @ direction
    closest = np.einsum("ij,ij->i", to_centre, to_centre) - along * along
    return np.flatnonzero((along > 0) & (closest <= radius * radius) & store.live)


def table(results: dict[str, dict[str, float]]) -> str:
    lines = [f"{'target':<16} {'measure':<34} {'value':>10}"]
    for target, figures in results.items():
        for key, value in figures.items():
            unit = "" if key.endswith("hit") else " ms"
            shown = f"{value:.0%}" if key.endswith("hit") else f"{value:.3f}"
            label = f"{key} rays" if key.isdigit() else key
            lines.append(f"{target:<16} {label:<34} {shown:>10}{unit}")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=7, help="timed calls per figure")
    parser.add_argument("--json", type=Path, default=None, metavar="PATH")
    parser.add_argument("--quick", action="store_true", help="1,000 cubes and 100 rays only")
    args = parser.parse_args()
    rays = (1, 100) if args.quick else RAY_COUNTS
    cubes = CUBE_COUNTS[:1] if args.quick else CUBE_COUNTS
    results = {"demo terrain": bench_terrain(args.runs, rays)}
    for count in cubes:
        results[f"{count:,} cubes"] = bench_cubes(count, args.runs, rays)
    print(table(results))
    if args.json is not None:
        args.json.write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
