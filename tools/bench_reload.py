"""Benchmark shader hot reload: edit-to-screen latency, and what the watcher costs idle.

Latency: a frame loop paced at ``--fps`` draws the demo level headless from a temporary
copy of ``shaders/``; another process (the editor) rewrites a file in place at a random
moment, ``--edits``
times, and the loop notes when the first frame drawn with the new program has finished
(``ctx.finish()``), checking its pixels. Two kinds of edit: the sky fragment shader (one
program) and ``include/lighting.glsl`` (two programs include it). The figures include the
debounce (``--debounce``), the wait for a frame boundary, the compile and the frame itself
(on a CPU renderer, the first frame with a new program also pays its JIT compile: "swap
fr."). "half-seen" counts saves the loop saw half-written for longer than the debounce
(the editor was held off the CPU between truncating and writing); each is one compile
error that the rest of the save fixes.

Idle cost: with nothing changing, the loop calls ``poll()`` at the frame rate; one-second
windows of that alternate with windows that only sleep, and the difference of the medians
of the process CPU time is the reloader's share of one core ("process"); the "poll wall"
figure is the mean wall time of a ``poll()`` call times the frame rate, an upper bound that
also counts time the process was preempted. Both are shown for the default sweep interval
and for a sweep on every frame.

    python tools/bench_reload.py [--edits 50] [--idle-seconds 10] [--passes skybox]
                                 [--json reload.json]
"""

from __future__ import annotations

import argparse
import json
import logging
import multiprocessing
import random
import shutil
import statistics
import sys
import tempfile
import time
from dataclasses import dataclass
from multiprocessing.connection import Connection
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from engine.headless import create_headless_context  # noqa: E402
from engine.render.pipeline import Pipeline  # noqa: E402
from engine.render.target import OffscreenTarget  # noqa: E402
from engine.renderer import Renderer  # noqa: E402
from engine.resources.finder import AssetFinder  # noqa: E402
from engine.resources.hot_reload import DEFAULT_INTERVAL, HotReloader  # noqa: E402
from engine.resources.manager import ResourceManager  # noqa: E402
from engine.resources.watcher import DEFAULT_DEBOUNCE  # noqa: E402
from engine.world import World  # noqa: E402
from game import demo, paths  # noqa: E402

SKY_EDIT = "skybox.frag"
INCLUDE_EDIT = "include/lighting.glsl"


def percentile(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else float("nan")


def solid_sky(rgb: tuple[int, int, int], pad: int) -> str:
    r, g, b = (c / 255.0 for c in rgb)
    return (
        f"#version 330 core\n// edit{' ' * pad}\nout vec4 f_colour;\n"
        f"void main() {{ f_colour = vec4({r:.4f}, {g:.4f}, {b:.4f}, 1.0); }}\n"
    )


@dataclass
class Edit:
    """One write, and what the frame loop saw of it."""

    text: str
    expect: tuple[int, int, int] | None
    written_at: float | None = None
    latency: float | None = None


def _writer(conn: Connection, path: str) -> None:
    """Child process: the editor. Sleep, write in place, report when the write returned.

    A separate process, as an editor is: a writer thread in the game's process can be held
    off by the GIL between truncating and writing, which no real editor is.
    """
    while True:
        job = conn.recv()
        if job is None:
            return
        delay, text = job
        time.sleep(delay)
        with open(path, "w", encoding="utf-8") as f:
            f.write(text)
        conn.send(time.perf_counter())  # CLOCK_MONOTONIC: the same clock in both processes


class Scene:
    def __init__(
        self, shaders: Path, size: tuple[int, int], debounce: float, passes: list[str]
    ) -> None:
        self.ctx = create_headless_context()
        self.size = size
        self.world = World()
        demo.build_demo(self.world, demo.CameraStart(pitch=10.0))
        self.resources = ResourceManager(self.ctx, AssetFinder([paths.ASSETS]), [shaders])
        pipeline = Pipeline.from_names(["skybox", "terrain", "water"])
        pipeline.only(passes)
        self.renderer = Renderer(self.ctx, self.resources, pipeline)
        self.target = OffscreenTarget(self.ctx, size)
        self.reloader = HotReloader(self.resources, debounce=debounce)
        self.draw()
        self.reloader.poll()

    def draw(self) -> None:
        self.reloader.run_frame(
            lambda: self.renderer.draw(self.world, self.target.framebuffer, self.size, 0.0)
        )
        self.ctx.finish()

    def sky_pixel(self) -> tuple[int, int, int]:
        data = self.target.framebuffer.read(
            viewport=(self.size[0] // 2, self.size[1] - 2, 1, 1), components=3
        )
        return tuple(data)  # type: ignore[return-value]

    def close(self) -> None:
        self.reloader.close()
        self.target.release()
        self.renderer.release()
        self.resources.close()
        self.world.delete()
        self.ctx.release()


def measure_latency(
    scene: Scene, shaders: Path, which: str, edits: int, fps: float, seed: int
) -> dict:
    """Have another process write ``edits`` times; time each until its frame is done."""
    rng = random.Random(seed)
    path = shaders / which
    original = path.read_text()
    programs = ["skybox"] if which == SKY_EDIT else ["terrain", "water"]
    plan: list[Edit] = []
    for i in range(edits):
        if which == SKY_EDIT:
            colour = (rng.randrange(256), rng.randrange(256), rng.randrange(256))
            plan.append(Edit(solid_sky(colour, i % 2), colour))
        else:
            plan.append(Edit(original + f"\n// edit {i}{' ' * (i % 2)}\n", None))
    frame_times: list[float] = []
    swap_frames: list[float] = []
    failed = 0
    spawn = multiprocessing.get_context("spawn")
    parent, child = spawn.Pipe()
    editor = spawn.Process(target=_writer, args=(child, str(path)), daemon=True)
    editor.start()
    period = 1.0 / fps
    try:
        for edit in plan:
            generations = {n: scene.resources.program_generation(n) for n in programs}
            parent.send((rng.uniform(0.05, 0.2), edit.text))  # a random phase against frames
            deadline = time.perf_counter() + 10.0
            while edit.latency is None:
                if time.perf_counter() > deadline:
                    raise SystemExit(f"{which}: an edit did not reach the screen in 10 s")
                start = time.perf_counter()
                failed += sum(1 for r in scene.reloader.poll() if not r.ok)
                swapped = all(
                    scene.resources.program_generation(n) > generations[n] for n in programs
                )
                scene.draw()
                end = time.perf_counter()
                frame_times.append(end - start)
                if edit.written_at is None and parent.poll():
                    edit.written_at = parent.recv()
                if swapped:
                    if edit.written_at is None:
                        edit.written_at = parent.recv()
                    if edit.expect is not None:
                        seen = scene.sky_pixel()
                        if max(abs(a - b) for a, b in zip(seen, edit.expect, strict=True)) > 1:
                            raise SystemExit(f"the edit drew {seen}, expected {edit.expect}")
                    edit.latency = end - edit.written_at
                    swap_frames.append(end - start)
                time.sleep(max(0.0, period - (time.perf_counter() - start)))
    finally:
        parent.send(None)
        editor.join(5.0)
        path.write_text(original)
    latencies = [e.latency * 1e3 for e in plan if e.latency is not None]
    return {
        "edits": edits,
        "median_ms": statistics.median(latencies),
        "p90_ms": percentile(latencies, 90),
        "max_ms": max(latencies),
        "frame_ms_median": statistics.median(frame_times) * 1e3,
        # The frame that swapped: the compile, and the driver's first draw with the program.
        "swap_frame_ms_median": statistics.median(swap_frames) * 1e3,
        "errors_left": len(scene.reloader.errors),
        # Saves seen half-written for longer than the debounce (the editor process held off
        # the CPU between truncating and writing): a compile error the next write fixes.
        "transient_failures": failed,
    }


def measure_idle(
    scene: Scene, seconds: float, fps: float, interval: float, draw_sky: bool = False
) -> dict:
    """CPU share of one core: windows that poll against windows that do not, alternated.

    The loop calls ``poll()`` at ``fps``; the reloader sweeps at most once per ``interval``.
    Each window is one second; the process CPU time of a window without polls is what the
    loop costs without the reloader, so the difference of the medians is the reloader's.
    With ``draw_sky`` every tick also draws a frame of the sky pass alone, as a game loop
    wakes up for a frame's work (on this VM the first system call after a sleep costs tens
    of microseconds; in a loop without other work the reloader's ``stat`` pays it).
    """
    scene.reloader.interval = interval
    pipeline = scene.renderer.pipeline
    enabled = {p.name: p.enabled for p in pipeline.passes}
    if draw_sky:
        pipeline.only(["skybox"])
    period = 1.0 / fps
    polling: list[float] = []
    sleeping: list[float] = []
    poll_us: list[float] = []
    sweeps_before = scene.reloader.sweeps
    polled_for = 0.0
    for window in range(max(1, int(round(seconds))) * 2):
        is_polling = window % 2 == 0
        cpu0, wall0 = time.process_time(), time.perf_counter()
        while time.perf_counter() - wall0 < 1.0:
            tick = time.perf_counter()
            if draw_sky:
                scene.draw()
            if is_polling:
                before = time.perf_counter()
                scene.reloader.poll()
                poll_us.append((time.perf_counter() - before) * 1e6)
            time.sleep(max(0.0, period - (time.perf_counter() - tick)))
        wall = time.perf_counter() - wall0
        share = (time.process_time() - cpu0) / wall * 100.0
        (polling if is_polling else sleeping).append(share)
        if is_polling:
            polled_for += wall
    sweeps_per_second = (scene.reloader.sweeps - sweeps_before) / polled_for
    for render_pass in pipeline.passes:
        render_pass.enabled = enabled[render_pass.name]
    return {
        "loop": "sky frame + poll" if draw_sky else "poll only",
        "interval_ms": interval * 1e3,
        "watched_paths": len(scene.reloader.watched_files()),
        "polls_per_second": fps,
        "sweeps_per_second": sweeps_per_second,
        "poll_us_mean": statistics.fmean(poll_us),
        "cpu_percent_from_poll_time": statistics.fmean(poll_us) * fps / 1e4,
        "process_cpu_percent_polling": statistics.median(polling),
        "process_cpu_percent_sleeping": statistics.median(sleeping),
        "cpu_percent": max(0.0, statistics.median(polling) - statistics.median(sleeping)),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--edits", type=int, default=50)
    parser.add_argument("--idle-seconds", type=float, default=10.0)
    parser.add_argument("--fps", type=float, default=60.0)
    parser.add_argument("--size", default="320x180", metavar="WxH")
    parser.add_argument("--debounce", type=float, default=DEFAULT_DEBOUNCE, metavar="SECONDS")
    parser.add_argument(
        "--passes",
        default="skybox,terrain,water",
        metavar="A,B",
        help="passes to draw; skybox alone leaves out the terrain's cost on a CPU renderer",
    )
    parser.add_argument("--seed", type=int, default=4)
    parser.add_argument("--json", type=Path, default=None, metavar="PATH")
    args = parser.parse_args(argv)
    # A save seen half-written is counted in the table; its one log line would only get
    # in the table's way.
    logging.getLogger("engine.resources.hot_reload").setLevel(logging.CRITICAL)
    size = tuple(int(v) for v in args.size.lower().split("x"))

    with tempfile.TemporaryDirectory() as tmp:
        shaders = Path(tmp) / "shaders"
        shutil.copytree(paths.SHADERS, shaders)
        passes = [name.strip() for name in args.passes.split(",") if name.strip()]
        scene = Scene(shaders, size, args.debounce, passes)  # type: ignore[arg-type]
        try:
            results = {
                "settings": {
                    "size": args.size,
                    "passes": passes,
                    "fps": args.fps,
                    "debounce_ms": args.debounce * 1e3,
                    "renderer": scene.ctx.info.get("GL_RENDERER", "?"),
                },
                "latency": {
                    SKY_EDIT: measure_latency(
                        scene, shaders, SKY_EDIT, args.edits, args.fps, args.seed
                    ),
                    INCLUDE_EDIT: measure_latency(
                        scene, shaders, INCLUDE_EDIT, args.edits, args.fps, args.seed + 1
                    ),
                },
                "idle": {
                    "default": measure_idle(scene, args.idle_seconds, args.fps, DEFAULT_INTERVAL),
                    "every_frame": measure_idle(scene, args.idle_seconds, args.fps, 0.0),
                    "default_in_frame_loop": measure_idle(
                        scene, args.idle_seconds, args.fps, DEFAULT_INTERVAL, draw_sky=True
                    ),
                },
            }
        finally:
            scene.close()
    print_table(results)
    if args.json is not None:
        args.json.write_text(json.dumps(results, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


def print_table(results: dict) -> None:
    s = results["settings"]
    print(
        f"hot reload: {s['size']}, passes {','.join(s['passes'])}, frames paced to "
        f"{s['fps']:.0f} fps, debounce {s['debounce_ms']:.0f} ms, {s['renderer']}"
    )
    print(
        f"{'edit: write -> new frame done':<32}{'median':>9}{'p90':>9}{'max':>9}"
        f"{'frame':>9}{'swap fr.':>10}{'half-seen':>11}"
    )
    for name, row in results["latency"].items():
        label = f"{name} x{row['edits']}"
        print(
            f"{label:<32}{row['median_ms']:>7.1f}ms{row['p90_ms']:>7.1f}ms{row['max_ms']:>7.1f}ms"
            f"{row['frame_ms_median']:>7.1f}ms{row['swap_frame_ms_median']:>8.1f}ms"
            f"{row['transient_failures']:>11}"
        )
    print(
        f"{'idle, poll() at the frame rate':<32}{'sweeps/s':>9}{'paths':>7}{'us/poll':>9}"
        f"{'CPU% (poll wall)':>18}{'CPU% (process)':>16}"
    )
    for row in results["idle"].values():
        every = f"{row['interval_ms']:.0f} ms" if row["interval_ms"] else "every poll"
        label = f"{row['loop']}, sweep {every}"
        print(
            f"{label:<32}{row['sweeps_per_second']:>9.1f}{row['watched_paths']:>7}"
            f"{row['poll_us_mean']:>9.1f}{row['cpu_percent_from_poll_time']:>17.2f}%"
            f"{row['cpu_percent']:>15.2f}%"
        )


if __name__ == "__main__":
    sys.exit(main())
