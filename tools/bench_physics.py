"""Benchmark colliders: milliseconds per step of the broad and narrow phase.

Prints a table and, with ``--json PATH``, writes the figures; each is the median of
``--runs`` timed steps (after the untimed first step, which gathers the colliders and
builds the grid, timed on its own), in one process, for 100, 1,000 and 10,000 colliders
(1x, 10x, 100x): a third each spheres, boxes and capsules, scattered over a field that
grows with their number so that each touches about one other, on a floor box they all
stand on (a big collider outside the grid):

- ``static``: a step in which nothing moved (the answer of the step before is kept);
- ``10% moving``: every tenth collider moved a little since the last step, so the grid is
  looked up for the movers and the narrow phase tests the pairs they are in (the Python
  loop that moves them is timed on its own row: that is the game's cost, not the step's),
  and the broad phase alone (the grid look-ups, no exact tests) on another;
- ``a collider spawned``: an entity with a collider made, then a step (esper's query
  made again, the new collider fitted and looked up; the others keep their rows);
- ``baseline``: a hand-written numpy test of every pair's bounding spheres (no grid,
  candidates only, no exact test), the approach whose cost grows with the square of the
  count; above ``--baseline-limit`` colliders it is left out;
- with pybullet installed, 1,000 boxes falling onto a floor: a step of the engine's
  rigid-body system (Bullet's step and the poses written into the transforms) against
  the same boxes driven by pybullet directly (its step and reading every pose), each
  the median of ``--runs`` steps taken while the boxes are still falling.

Times are the CPU time of the thread (``--wall``: the wall clock), steadier than the wall
clock on a shared machine; everything here runs on the calling thread (numpy, Bullet).

    python tools/bench_physics.py [--runs 7] [--json out.json] [--quick] [--wall]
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

from engine.components import Collider, Transform  # noqa: E402
from engine.physics import physics_scene  # noqa: E402
from engine.world import World  # noqa: E402

COUNTS = (100, 1_000, 10_000)
SHAPES = ("sphere", "box", "capsule")
SPACING = 3.0  # field units per collider along a side: about one neighbour touching


Clock = Callable[[], float]


def median_ms(
    call: Callable[[], object],
    runs: int,
    before: Callable[[], object],
    clock: Clock = time.thread_time,
) -> float:
    """The median of ``runs`` timings of ``call`` (``before`` runs untimed before each)."""
    times = []
    for _ in range(runs):
        before()
        start = clock()
        call()
        times.append(clock() - start)
    return statistics.median(times) * 1e3


def field(world: World, count: int, rng: np.random.Generator) -> list[Transform]:
    """``count`` colliders over a square field on a floor; their transforms."""
    side = SPACING * np.sqrt(count)
    transforms = []
    for k in range(count):
        x, z = rng.uniform(0.0, side, 2)
        transform = Transform(position=(x, 1.0, z), rotation=(0.0, rng.uniform(0, 360), 0.0))
        shape = SHAPES[k % 3]
        collider = Collider(shape=shape, size=(2.0, 2.0, 2.0), radius=1.0, height=3.0)
        world.create_entity(transform, collider)
        transforms.append(transform)
    floor = Transform(position=(side / 2, -0.5, side / 2))
    world.create_entity(floor, Collider(size=(side + 4, 1.0, side + 4)))
    return transforms


def bench(
    count: int, runs: int, baseline_limit: int, clock: Clock = time.thread_time
) -> dict[str, float]:
    """Every figure of one field of ``count`` colliders (see the module)."""
    world = World()
    try:
        rng = np.random.default_rng(count)
        transforms = field(world, count, rng)
        scene = physics_scene(world)
        out: dict[str, float] = {}
        start = clock()
        scene.step()
        out["first step (gather, build)"] = (clock() - start) * 1e3
        out["static"] = median_ms(scene.step, runs, lambda: None, clock)
        moving = transforms[::10]
        offsets = rng.normal(0.0, 0.05, (len(moving), 3))

        def move() -> None:
            for t, d in zip(moving, offsets, strict=True):
                t.position += d

        out["10% moving"] = median_ms(scene.step, runs, move, clock)
        out["10% moving: moving them (Python)"] = median_ms(move, runs, lambda: None, clock)
        moved: list[np.ndarray] = []

        def move_and_place() -> None:
            move()
            moved[:] = [scene.refresh()]  # the store synced, the movers' shapes placed

        def broad() -> None:
            rows = moved[0]
            scene.broad.update(rows, scene.colliders.lows[rows], scene.colliders.highs[rows])

        out["10% moving: broad phase alone"] = median_ms(broad, runs, move_and_place, clock)
        out["contacts per step"] = float(len(scene.step().a))
        spawned: list[int] = []

        def spawn() -> None:
            where = (float(rng.uniform(0, 10)), 1.0, float(rng.uniform(0, 10)))
            box = Collider(size=(2.0, 2.0, 2.0))
            spawned.append(world.create_entity(Transform(position=where), box))
            scene.step()

        out["a collider spawned (and a step)"] = median_ms(spawn, runs, lambda: None, clock)
        if count <= baseline_limit:
            out["baseline: all pairs' spheres"] = median_ms(
                lambda: sphere_pairs(world), runs, lambda: None, clock
            )
        return out
    finally:
        world.delete()


def bench_bodies(count: int, runs: int, clock: Clock = time.thread_time) -> dict[str, float] | None:
    """The rigid-body system against pybullet driven by hand, ``count`` falling boxes."""
    try:
        import pybullet
    except ImportError:
        return None
    from engine.clock import SceneClock
    from engine.components import RigidBody
    from engine.physics.rigid import RigidBodySystem

    side = int(np.ceil(np.sqrt(count)))
    places = [(2.0 * (k % side), 3.0 + (k // side) % 3, 2.0 * (k // side)) for k in range(count)]
    world = World()
    try:
        world.create_entity(
            Transform(position=(side, -0.5, side)), Collider(size=(4 * side, 1, 4 * side))
        )
        for place in places:
            world.create_entity(Transform(position=place), Collider(size=(1, 1, 1)), RigidBody())
        scene_clock = SceneClock()
        scene_clock.dt = 1 / 120
        system = RigidBodySystem(world)
        system.process(scene_clock)  # the bodies made
        engine_ms = median_ms(lambda: system.process(scene_clock), runs, lambda: None, clock)
        if system.bodies is not None:
            system.bodies.close()
    finally:
        world.delete()
    client = pybullet.connect(pybullet.DIRECT)
    try:
        pybullet.setGravity(0, -9.81, 0, physicsClientId=client)
        pybullet.setTimeStep(1 / 120, physicsClientId=client)
        ground = pybullet.createCollisionShape(
            pybullet.GEOM_BOX, halfExtents=[2 * side, 0.5, 2 * side], physicsClientId=client
        )
        pybullet.createMultiBody(0, ground, basePosition=[side, -0.5, side], physicsClientId=client)
        cube = pybullet.createCollisionShape(
            pybullet.GEOM_BOX, halfExtents=[0.5, 0.5, 0.5], physicsClientId=client
        )
        bodies = [
            pybullet.createMultiBody(1.0, cube, basePosition=p, physicsClientId=client)
            for p in places
        ]

        def direct() -> None:
            pybullet.stepSimulation(physicsClientId=client)
            for body in bodies:
                pybullet.getBasePositionAndOrientation(body, physicsClientId=client)

        direct()
        direct_ms = median_ms(direct, runs, lambda: None, clock)
    finally:
        pybullet.disconnect(physicsClientId=client)
    return {
        "engine: rigid-body step": engine_ms,
        "pybullet directly": direct_ms,
        "engine / direct": engine_ms / direct_ms,
    }


def sphere_pairs(world: World) -> int:
    """Every pair's bounding spheres in numpy, by rows of the pair matrix."""
    found = physics_scene(world).colliders
    live = found.live  # rows of colliders that went are empty boxes: not there
    centres = (found.lows[live] + found.highs[live]) / 2.0
    radii = np.linalg.norm(found.highs[live] - found.lows[live], axis=1) / 2.0
    total = 0
    step = max(1, 4_000_000 // max(len(centres), 1))
    for start in range(0, len(centres), step):
        part = centres[start : start + step]
        d = np.linalg.norm(part[:, None, :] - centres[None, :, :], axis=2)
        total += int((d <= radii[start : start + step, None] + radii[None, :]).sum())
    return total


def table(results: dict[str, dict[str, float]]) -> str:
    lines = [f"{'colliders':<10} {'measure':<34} {'value':>10}"]
    for count, figures in results.items():
        for key, value in figures.items():
            counted = key.startswith("contacts")
            ratio = " / " in key
            shown = f"{value:.0f}" if counted else f"{value:.2f}x" if ratio else f"{value:.3f}"
            unit = "" if counted or ratio else " ms"
            lines.append(f"{count:<10} {key:<34} {shown:>10}{unit}")
    return "\n".join(lines)


def main() -> int:
    """Run the benchmark from the command line."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=7, help="timed steps per figure")
    parser.add_argument("--json", type=Path, default=None, metavar="PATH")
    parser.add_argument("--quick", action="store_true", help="100 and 1,000 colliders only")
    parser.add_argument("--baseline-limit", type=int, default=10_000)
    parser.add_argument("--wall", action="store_true", help="the wall clock, not CPU time")
    args = parser.parse_args()
    clock = time.perf_counter if args.wall else time.thread_time
    counts = COUNTS[:2] if args.quick else COUNTS
    results = {f"{n:,}": bench(n, args.runs, args.baseline_limit, clock) for n in counts}
    bodies = bench_bodies(100 if args.quick else 1_000, args.runs, clock)
    if bodies is not None:
        results["bodies"] = bodies
    print(table(results))
    if args.json is not None:
        args.json.write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
