"""Measure issue 22's lit-pass changes side by side: each one against the code without it.

For each case two renderers draw the same world (10,000 lit cubes from
``bench_entities.py``) into one target, alternating frame by frame in one process, so
the machine's load hits both alike; the figure is each side's median frame (to
``ctx.finish()``), the ratio after / before, and the mean |difference| of their last
pictures in levels of 255. Cases:

- ``closed``: a double-sided cube the eye is outside of drawn with back faces culled,
  against both sides drawn;
- ``casters``: the shadow pass's cached non-caster set against walking every material
  each frame (as before), a still scene with a sun; also the engine's own CPU (the frame
  less the time inside draw calls and ``finish``);
- ``no_bump``: the ``NO_BUMP`` variant of ``lit`` against the plain program;
- ``sorted``: opaque instances nearest first against batch order;
- ``static``: static batching (``settle_frames`` 30, cells of 150 and 400 units)
  against instancing alone.

    python tools/bench_lit_options.py [--cases casters,no_bump,sorted,static]
        [--sizes 640x360,64x36] [--layouts front,field] [--frames 20] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_entities  # noqa: E402

from engine.components import Material, Sun  # noqa: E402
from engine.headless import create_headless_context  # noqa: E402
from engine.render.pipeline import Pipeline  # noqa: E402
from engine.render.target import OffscreenTarget  # noqa: E402
from engine.renderer import Renderer  # noqa: E402
from engine.resources.finder import AssetFinder  # noqa: E402
from engine.resources.manager import ResourceManager  # noqa: E402
from engine.world import World  # noqa: E402
from game import paths  # noqa: E402

Configure = Callable[[Renderer], None]


class WalkEveryMaterial:
    """The shadow pass's non-caster look-up as it was: every material, every frame."""

    walks = 0

    def get(self, world: World) -> frozenset[int]:
        return frozenset(e for e, m in world.query_component(Material) if not m.cast_shadows)

    def forget(self) -> None:
        pass


def _walk(renderer: Renderer) -> None:
    renderer.pipeline.get("sun_shadows").non_casters = WalkEveryMaterial()  # type: ignore[attr-defined]


def _plain(renderer: Renderer) -> None:
    lit = renderer.pipeline.get("lit")
    lit.program_for = lambda material: material.program  # type: ignore[attr-defined]


def _unsorted(renderer: Renderer) -> None:
    renderer.pipeline.get("lit").front_to_back = False  # type: ignore[attr-defined]


def _static(cell: float) -> Configure:
    def configure(renderer: Renderer) -> None:
        lit = renderer.pipeline.get("lit")
        lit.settle_frames, lit.static_cell = 30, cell  # type: ignore[attr-defined]

    return configure


def _both_sides(renderer: Renderer) -> None:
    renderer.pipeline.get("lit").cull_closed = False  # type: ignore[attr-defined]


def _nothing(renderer: Renderer) -> None:
    pass


# case -> (passes, sun, double_sided values, [(label, before, after)])
CASES: dict[
    str, tuple[list[str], bool, tuple[bool, ...], list[tuple[str, Configure, Configure]]]
] = {
    "casters": (["sun_shadows", "lit"], True, (True, False), [("cached", _walk, _nothing)]),
    "closed": (["lit"], False, (True,), [("closed, outside", _both_sides, _nothing)]),
    "no_bump": (["lit"], False, (False,), [("NO_BUMP", _plain, _nothing)]),
    "sorted": (["lit"], False, (True,), [("nearest first", _unsorted, _nothing)]),
    "static": (
        ["lit"],
        False,
        (False,),
        [
            ("groups, cell 150", _nothing, _static(150.0)),
            ("groups, cell 400", _nothing, _static(400.0)),
        ],
    ),
}
WARM = 35  # frames before timing: static groups form after 30


def measure(
    ctx: Any, case: str, size: tuple[int, int], layout: str, frames: int
) -> list[dict[str, Any]]:
    passes, sun, doubles, pairs = CASES[case]
    rows = []
    for double in doubles:
        for label, before, after in pairs:
            positions, camera = bench_entities.layout(10_000, layout)
            world, _transforms = bench_entities.build_world(positions, camera)
            if sun:
                world.create_entity(Sun())
            for _entity, material in world.component_list(Material):
                material.double_sided = double
            resources = ResourceManager(ctx, AssetFinder([paths.ASSETS]), [paths.SHADERS])
            sides = {"before": Renderer(ctx, resources, Pipeline.build(passes)),
                     "after": Renderer(ctx, resources, Pipeline.build(passes))}  # fmt: skip
            before(sides["before"])
            after(sides["after"])
            target = OffscreenTarget(ctx, size)
            frame_ms: dict[str, list[float]] = {k: [] for k in sides}
            cpu_ms: dict[str, list[float]] = {k: [] for k in sides}
            pictures: dict[str, np.ndarray] = {}
            try:
                for index in range(2 * (WARM + frames)):
                    side = ("before", "after")[index % 2]
                    with bench_entities.DrawClock() as clock:
                        start = time.perf_counter()
                        sides[side].draw(world, target.framebuffer, size, 0.0)
                        finish = time.perf_counter()
                        ctx.finish()
                        total = time.perf_counter() - start
                        clock.seconds += time.perf_counter() - finish
                    if index >= 2 * WARM:
                        frame_ms[side].append(total * 1e3)
                        cpu_ms[side].append((total - clock.seconds) * 1e3)
                    if index >= 2 * (WARM + frames) - 2:
                        pictures[side] = np.asarray(target.read_image(), dtype=np.float64)
            finally:
                for renderer in sides.values():
                    renderer.release()
                target.release()
                resources.close()
                world.delete()
            median = {k: statistics.median(v) for k, v in frame_ms.items()}
            cpu = {k: statistics.median(v) for k, v in cpu_ms.items()}
            rows.append(
                {
                    "case": case, "change": label, "size": f"{size[0]}x{size[1]}",
                    "layout": layout, "double_sided": double,
                    "before_ms": median["before"], "after_ms": median["after"],
                    "ratio": median["after"] / median["before"],
                    "before_cpu_ms": cpu["before"], "after_cpu_ms": cpu["after"],
                    "picture_diff": float(np.abs(pictures["after"] - pictures["before"]).mean()),
                }
            )  # fmt: skip
            print_row(rows[-1])
    return rows


def print_row(row: dict[str, Any]) -> None:
    print(
        f"{row['case']:<8} {row['change']:<17} {row['size']:>8} {row['layout']:<5} "
        f"double={row['double_sided']!s:<5} before {row['before_ms']:7.2f} "
        f"after {row['after_ms']:7.2f} ratio {row['ratio']:.2f}  CPU "
        f"{row['before_cpu_ms']:.2f} -> {row['after_cpu_ms']:.2f}  diff {row['picture_diff']:.4f}",
        flush=True,
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cases", default=",".join(CASES))
    parser.add_argument("--sizes", default="640x360,64x36")
    parser.add_argument("--layouts", default="front,field")
    parser.add_argument("--frames", type=int, default=20)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    ctx = create_headless_context()
    rows: list[dict[str, Any]] = []
    try:
        for case in args.cases.split(","):
            for text in args.sizes.split(","):
                width, height = (int(v) for v in text.split("x"))
                for layout in args.layouts.split(","):
                    rows += measure(ctx, case, (width, height), layout, args.frames)
    finally:
        ctx.release()
    if args.json:
        args.json.write_text(json.dumps({"rows": rows}, indent=2))
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
