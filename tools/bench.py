"""Benchmark the demo level: the engine beside a hand-written moderngl baseline.

Prints a table and, with ``--json PATH``, writes the figures. Engine and baseline frames
alternate in small blocks within one run, so machine noise hits both alike; every figure
is a median. Frame time is measured to ``ctx.finish()`` (llvmpipe rasterises on worker
threads until then); GPU time comes from GL time-elapsed queries.

    python tools/bench.py [--frames 300] [--size 1280x720] [--json bench.json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from engine.clock import SceneClock  # noqa: E402
from engine.headless import create_headless_context  # noqa: E402
from engine.render.pipeline import Pipeline  # noqa: E402
from engine.render.target import OffscreenTarget  # noqa: E402
from engine.renderer import Renderer  # noqa: E402
from engine.resources import meshes  # noqa: E402
from engine.resources.finder import AssetFinder  # noqa: E402
from engine.resources.manager import ResourceManager  # noqa: E402
from engine.systems import WaterFlowSystem  # noqa: E402
from engine.world import World  # noqa: E402
from game import demo, paths  # noqa: E402
from tools.baseline_renderer import BaselineRenderer  # noqa: E402

BLOCK = 10


def median(values: list[float]) -> float:
    return statistics.median(values) if values else float("nan")


def bench_frames(frames: int, size: tuple[int, int]) -> dict:
    """Median CPU, GPU and frame milliseconds, per pass and in total, engine and baseline."""
    ctx = create_headless_context()
    world = World()
    camera = demo.CameraStart()
    demo.build_demo(world, camera)
    resources = ResourceManager(ctx, AssetFinder([paths.ASSETS]), [paths.SHADERS])
    pipeline = Pipeline.from_names(["skybox", "terrain", "water"])
    pipeline.measure_gpu = True
    renderer = Renderer(ctx, resources, pipeline)
    world.add_processor(WaterFlowSystem())
    baseline = BaselineRenderer(ctx, camera)
    target = OffscreenTarget(ctx, size)
    query = ctx.query(time=True)
    clock = SceneClock()
    engine_rows: dict[str, list[float]] = {"frame": [], "cpu": [], "gpu": []}
    per_pass: dict[str, dict[str, list[float]]] = {
        n: {"cpu": [], "gpu": []} for n in pipeline.names
    }
    base_rows: dict[str, list[float]] = {"frame": [], "cpu": [], "gpu": []}

    def engine_frame(record: bool) -> None:
        start = time.perf_counter()
        clock.advance(1 / 60)
        world.process(clock)
        renderer.draw(world, target.framebuffer, size, clock.time)
        submitted = time.perf_counter()
        ctx.finish()
        end = time.perf_counter()
        pipeline.collect_gpu_timings()
        if record:
            engine_rows["frame"].append((end - start) * 1e3)
            engine_rows["cpu"].append((submitted - start) * 1e3)
            engine_rows["gpu"].append(sum(t.gpu_ms for t in pipeline.timings.values()))
            for name, timing in pipeline.timings.items():
                per_pass[name]["cpu"].append(timing.cpu_ms)
                per_pass[name]["gpu"].append(timing.gpu_ms)

    def baseline_frame(record: bool) -> None:
        start = time.perf_counter()
        clock.advance(1 / 60)
        with query:
            baseline.draw(target.framebuffer, size, clock.time)
        submitted = time.perf_counter()
        ctx.finish()
        end = time.perf_counter()
        if record:
            base_rows["frame"].append((end - start) * 1e3)
            base_rows["cpu"].append((submitted - start) * 1e3)
            base_rows["gpu"].append(query.elapsed / 1e6)

    for _ in range(3):  # warm-up: caches, shader variants, first uploads
        engine_frame(False)
        baseline_frame(False)
    done = 0
    while done < frames:
        n = min(BLOCK, frames - done)
        for _ in range(n):
            engine_frame(True)
        for _ in range(n):
            baseline_frame(True)
        done += n

    renderer.draw(world, target.framebuffer, size, clock.time)
    engine_pixels = target.read_pixels().astype(np.int16)
    baseline.draw(target.framebuffer, size, clock.time)
    same_picture = float(np.abs(engine_pixels - target.read_pixels()).mean())

    target.release()
    baseline.release()
    renderer.release()
    resources.close()
    world.delete()
    ctx.release()
    result = {
        "size": list(size),
        "frames": frames,
        "engine": {k: median(v) for k, v in engine_rows.items()},
        "baseline": {k: median(v) for k, v in base_rows.items()},
        "passes": {n: {k: median(v) for k, v in d.items()} for n, d in per_pass.items()},
        "picture_mean_abs_diff": same_picture,
    }
    result["frame_ratio"] = result["engine"]["frame"] / result["baseline"]["frame"]
    return result


def bench_mesh(size: int = 1025, repeats: int = 5) -> dict:
    """Median seconds to build (and interleave) a size x size heightmap mesh."""
    heights = np.random.default_rng(7).random((size, size), dtype=np.float32) * 255
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        data = meshes.heightmap(heights)
        data.interleaved()
        times.append(time.perf_counter() - start)
    return {"size": size, "median_s": median(times), "min_s": min(times)}


def print_table(result: dict) -> None:
    frame = result["frame"]
    print(
        f"\nDemo level, {frame['size'][0]}x{frame['size'][1]}, {frame['frames']} frames each "
        "(medians, ms)"
    )
    print(f"{'':<22}{'CPU':>9}{'GPU':>9}{'frame':>9}")
    for name, row in frame["passes"].items():
        print(f"  pass {name:<17}{row['cpu']:>9.2f}{row['gpu']:>9.2f}{'':>9}")
    for label in ("engine", "baseline"):
        row = frame[label]
        print(f"{label + ' total':<22}{row['cpu']:>9.2f}{row['gpu']:>9.2f}{row['frame']:>9.2f}")
    print(f"engine / baseline frame time: {frame['frame_ratio']:.3f}  (target <= 1.10)")
    print(f"same picture: mean abs pixel difference {frame['picture_mean_abs_diff']:.3f}")
    mesh = result["mesh"]
    print(
        f"\nheightmap mesh {mesh['size']}x{mesh['size']}: median {mesh['median_s']:.3f} s "
        f"(min {mesh['min_s']:.3f} s; target < 0.5 s)"
    )
    if "window" in result:
        print("\nwindowed loop (tools/bench_window.py):")
        for name, value in result["window"].items():
            print(f"  {name:<40} {value}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument("--size", default="1280x720")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument(
        "--window",
        action="store_true",
        help="also measure the windowed loop under Xvfb (tools/bench_window.py)",
    )
    args = parser.parse_args(argv)
    w, h = (int(v) for v in args.size.split("x"))
    result = {"frame": bench_frames(args.frames, (w, h)), "mesh": bench_mesh()}
    if args.window:
        from tools.bench_window import measure_window_loop

        result["window"] = measure_window_loop(frames=min(args.frames, 300), size=(w, h))
    print_table(result)
    if args.json:
        args.json.write_text(json.dumps(result, indent=2))
        print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
