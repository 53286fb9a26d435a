"""Benchmark the hud pass: CPU ms a frame with 1, 20 and 200 strings all changing every frame.

Headless at 1280 x 720 over a cleared frame (no scene passes, so nothing else is timed).
Each frame every string gets a new value (``f"Score {n}"`` style, about 24 characters,
spread over the nine anchors and three alignments), then the frame is drawn through the
pipeline and finished; a last row holds the largest HUD still, to show what the pass's
reuse of an unchanged layout saves. **cpu ms** is the thread CPU time of the ``hud``
pass (``prepare`` + ``render``: collecting the components, the numpy layout, the buffer
write and the draw calls); **wall** is the pipeline's own wall-clock figure, what F3
shows. The game's own cost of setting the strings and the wait in ``ctx.finish()`` are
left out.

On llvmpipe a draw call shades and bins every vertex before it returns (the CPU doing a
GPU's work), so the table splits the pass's time: **driver** is the time inside the draw
calls, **engine** the rest (Python, numpy, the buffer write, state and uniforms): what
stays on the CPU with a GPU.

    python tools/bench_hud.py [--counts 1,20,200] [--frames 60] [--runs 5] [--json out.json]

Every figure is the median over the frames of a run, then the median over ``--runs``.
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

import moderngl

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from engine.components import Camera, ScreenText  # noqa: E402
from engine.headless import create_headless_context  # noqa: E402
from engine.render.hud_layout import ALIGNS, ANCHORS  # noqa: E402
from engine.render.pipeline import Pipeline  # noqa: E402
from engine.render.target import OffscreenTarget  # noqa: E402
from engine.renderer import Renderer  # noqa: E402
from engine.resources.finder import AssetFinder  # noqa: E402
from engine.resources.manager import ResourceManager  # noqa: E402
from engine.world import World  # noqa: E402
from game import paths  # noqa: E402

SIZE = (1280, 720)
TARGET_MS = 1.0  # the budget for 200 changing strings


class ThreadClock:
    """CPU time this thread spends in the hud pass, and inside its draw calls (tool-only
    instrumentation). Thread CPU time, not wall time: the machines this runs on are shared,
    and a descheduled thread's wait is nobody's cost; the pipeline's wall time is kept too."""

    def __init__(self, render_pass: Any) -> None:
        self.pass_s = 0.0
        self.draw_s = 0.0
        self._pass = render_pass
        self._draw = moderngl.VertexArray.render

    def _timed(self, call: Callable[..., None], field: str) -> Callable[..., None]:
        def timed(*args: Any, **kwargs: Any) -> None:
            start = time.thread_time()
            try:
                call(*args, **kwargs)
            finally:
                setattr(self, field, getattr(self, field) + time.thread_time() - start)

        return timed

    def __enter__(self) -> ThreadClock:
        self.pass_s = self.draw_s = 0.0
        self._pass.prepare = self._timed(type(self._pass).prepare.__get__(self._pass), "pass_s")
        self._pass.render = self._timed(type(self._pass).render.__get__(self._pass), "pass_s")
        moderngl.VertexArray.render = self._timed(self._draw, "draw_s")  # type: ignore[method-assign]
        return self

    def __exit__(self, *exc: object) -> None:
        del self._pass.prepare, self._pass.render
        moderngl.VertexArray.render = self._draw  # type: ignore[method-assign]


def bench_hud(
    count: int, frames: int = 60, size: tuple[int, int] = SIZE, changing: bool = True
) -> dict[str, float]:
    """Median CPU ms of the hud pass over ``frames`` frames of ``count`` strings, all
    changing every frame (or, ``changing`` False, set once: the pass's reuse)."""
    ctx = create_headless_context()
    resources = ResourceManager(ctx, AssetFinder([paths.ASSETS]), [paths.SHADERS])
    world = World()
    renderer = Renderer(ctx, resources, Pipeline.from_names(["hud"]))
    target = OffscreenTarget(ctx, size)
    anchors, aligns = list(ANCHORS), list(ALIGNS)
    try:
        world.create_entity(Camera())
        texts = [
            ScreenText(
                "",
                anchor=anchors[i % len(anchors)],  # type: ignore[arg-type]
                align=aligns[i % len(aligns)],  # type: ignore[arg-type]
                offset=(0.0, 18.0 * (i // len(anchors))),
                size=16.0,
            )
            for i in range(count)
        ]
        for text in texts:
            world.create_entity(text)
        times: list[float] = []
        walls: list[float] = []
        drivers: list[float] = []
        clock = ThreadClock(renderer.pipeline.get("hud"))
        for frame in range(frames + 5):  # the first frames bake the glyphs: not timed
            for i, text in enumerate(texts):
                if changing or not text.value:
                    text.value = f"Score {frame * 7919 + i:8d}  hp {frame % 100:3d}"
            with clock:
                renderer.draw(world, target.framebuffer, size, frame / 60.0)
            ctx.finish()
            if frame >= 5:
                times.append(clock.pass_s * 1e3)
                drivers.append(clock.draw_s * 1e3)
                walls.append(renderer.pipeline.timings["hud"].cpu_ms)
        glyphs = sum(len(t.value.replace(" ", "")) for t in texts)
        return {
            "strings": count,
            "changing": changing,
            "glyphs": glyphs,
            "cpu_ms": statistics.median(times),
            "driver_ms": statistics.median(drivers),
            "engine_ms": statistics.median(t - d for t, d in zip(times, drivers, strict=True)),
            "wall_ms": statistics.median(walls),
        }
    finally:
        target.release()
        renderer.release()
        resources.close()
        world.delete()
        ctx.release()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--counts", default="1,20,200", help="strings per run, comma-separated")
    parser.add_argument("--frames", type=int, default=60, help="timed frames a run")
    parser.add_argument("--runs", type=int, default=5, help="runs a count (median taken)")
    parser.add_argument("--json", type=Path, help="also write the rows to this file")
    args = parser.parse_args(argv)
    rows = []
    cases = [(int(c), True) for c in args.counts.split(",")]
    cases.append((cases[-1][0], False))  # the largest HUD again, holding still
    for count, changing in cases:
        runs = [bench_hud(count, args.frames, changing=changing) for _ in range(args.runs)]
        cpu = [r["cpu_ms"] for r in runs]
        rows.append(
            {
                "strings": count,
                "changing": changing,
                "glyphs": runs[0]["glyphs"],
                "cpu_ms": statistics.median(cpu),
                "driver_ms": statistics.median(r["driver_ms"] for r in runs),
                "engine_ms": statistics.median(r["engine_ms"] for r in runs),
                "wall_ms": statistics.median(r["wall_ms"] for r in runs),
                "runs_ms": cpu,
            }
        )
    print(f"hud pass, {SIZE[0]}x{SIZE[1]} headless, CPU ms a frame (medians)")
    header = f"{'strings':>8} {'changing':>9} {'glyphs':>7} {'cpu ms':>8} {'driver':>8}"
    print(f"{header} {'engine':>8} {'wall':>8}  runs (cpu ms)")
    for row in rows:
        runs_text = " ".join(f"{v:.3f}" for v in row["runs_ms"])
        print(
            f"{row['strings']:>8} {'every frame' if row['changing'] else 'no':>9} "
            f"{row['glyphs']:>7} {row['cpu_ms']:>8.3f} "
            f"{row['driver_ms']:>8.3f} {row['engine_ms']:>8.3f} {row['wall_ms']:>8.3f}  {runs_text}"
        )
    worst = next((r for r in rows if r["strings"] == 200 and r["changing"]), None)
    if worst is not None:
        verdict = "met" if worst["cpu_ms"] <= TARGET_MS else "NOT met"
        print(f"target: 200 strings <= {TARGET_MS} ms: {verdict}")
    if args.json is not None:
        args.json.write_text(json.dumps({"size": list(SIZE), "rows": rows}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
