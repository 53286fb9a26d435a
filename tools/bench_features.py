"""What each reflection feature costs a frame: planar reflection, soft shores, probes, MSAA.

Every configuration is a scene drawn at one view with some features on; all of them are
drawn in small blocks, round after round, in one run, so a change in the machine's load
hits them alike, and each is compared with the same view with every feature off. A frame
is the wall clock from the start of the draw to ``ctx.finish()`` after the MSAA resolve;
*work* is the CPU time of all the process's threads (llvmpipe's rasterising workers
included), steadier on a shared machine; *offscreen* the CPU time F3 shows for the
offscreen passes (on llvmpipe that includes the other views' vertex work). The growth
rows add planes and probes (each water plane is one more drawing of the scene at
``reflection_scale``; each probe updated every frame six drawings at its resolution).

    python tools/bench_features.py [--frames 30] [--rounds 1] [--size 1280x720] [--json PATH]

``tools/bench.py`` runs it too (its features table), unless ``--no-features``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import moderngl  # noqa: E402
import numpy as np  # noqa: E402

from engine.clock import SceneClock  # noqa: E402
from engine.components import (  # noqa: E402
    Material,
    Mesh,
    Name,
    ReflectionProbe,
    Reflective,
    Transform,
    Water,
)
from engine.headless import create_headless_context  # noqa: E402
from engine.render.frame import active_camera  # noqa: E402
from engine.render.gl_calls import load_raw_gl  # noqa: E402
from engine.render.instancing import copy_material  # noqa: E402
from engine.render.target import SceneTarget, supported_samples  # noqa: E402
from engine.renderer import Renderer  # noqa: E402
from engine.resources.manager import ResourceManager  # noqa: E402
from engine.scene import load_scene  # noqa: E402
from engine.scene.runtime import build_pipeline, preload  # noqa: E402
from engine.systems import scene_systems  # noqa: E402
from engine.world import World  # noqa: E402
from game import paths  # noqa: E402

BLOCK = 3
LEVELS = Path(__file__).resolve().parent.parent / "game" / "levels"
OFFSCREEN = ("reflection_probes", "planar_reflection")  # F3's rows for the other views
FEATURE_PASSES = (*OFFSCREEN, "scene_depth")

Edit = Callable[[World], None]


def features_off(world: World) -> None:
    """Every water back to the tutorial's; every probe drawn once only."""
    for _, water in world.query_component(Water):
        water.planar_reflection = False
        water.fresnel = False
        water.shore_depth = 0.0


def only(*names: str) -> Edit:
    """Every feature off, then the named water features on as the scene has them."""

    def edit(world: World) -> None:
        kept = {
            entity: (w.planar_reflection, w.fresnel, w.shore_depth)
            for entity, w in world.query_component(Water)
        }
        features_off(world)
        for entity, (planar, fresnel, shore) in kept.items():
            water = world.component(entity, Water)
            water.planar_reflection = planar and "planar" in names
            water.fresnel = fresnel and "fresnel" in names
            water.shore_depth = shore if "shore" in names else 0.0

    return edit


def as_played(world: World) -> None:
    """The scene as its file has it."""


def probes_every_frame(world: World) -> None:
    for _, probe in world.query_component(ReflectionProbe):
        probe.update, probe.interval = "every", 1


def probes_one_face(world: World) -> None:
    for _, probe in world.query_component(ReflectionProbe):
        probe.update = "face"


def no_probes(world: World) -> None:
    """The probe's sphere reflects the sky again, and no probe is drawn."""
    for entity, probe in list(world.query_component(ReflectionProbe)):
        world.remove_component(entity, type(probe))
        material = world.try_component(entity, Material)
        if material is not None:
            material.cubemaps = {"u_cube": "cubemaps/sky"}


def more_planes(count: int) -> Edit:
    """``count`` water planes at different levels (the demo's and lower ones), each with
    its own mirrored view: the cost of a reflection grows with the planes, not the waters."""

    def edit(world: World) -> None:
        for _, (transform, mesh, material, water) in list(
            world.query(Transform, Mesh, Material, Water)
        ):
            for i in range(1, count):
                copy = Transform(
                    transform.position - np.array([0.0, 4.0 * i, 0.0], np.float32),
                    transform.rotation.copy(),
                    transform.scale.copy(),
                )
                extra = Water(**{f.name: getattr(water, f.name) for f in fields(water) if f.init})
                world.create_entity(
                    Name(f"water-{i}"), copy, Mesh(mesh.kind), copy_material(material), extra
                )
            break

    return edit


def more_probes(count: int, update: str = "every") -> Edit:
    """``count`` chrome spheres around the gallery's, each with its own probe."""

    def edit(world: World) -> None:
        for _, probe in world.query_component(ReflectionProbe):
            probe.update, probe.interval = update, 1
        for _, (transform, probe) in list(world.query(Transform, ReflectionProbe)):
            for i in range(1, count):
                position = transform.position + np.array([120.0 * i, 0.0, 0.0], np.float32)
                name = f"ball-{i}"
                world.create_entity(
                    Name(name),
                    Transform(position, scale=transform.scale.copy()),
                    Mesh("sphere", None, {"segments": 64, "rings": 32}),
                    Material("reflective", cubemaps={"u_cube": f"probe:{name}"}),
                    Reflective(),
                    ReflectionProbe(probe.resolution, update, 1, probe.near, probe.far),
                )
            break

    return edit


@dataclass(frozen=True)
class Config:
    """One row: a scene at a view, an edit of its world, and the samples a pixel."""

    view: str
    label: str
    scene: str
    camera: tuple[tuple[float, float, float], float, float] | None
    edit: Edit
    samples: int = 1
    baseline: bool = False  # the row the view's other rows are compared with
    raw_gl: bool = True  # False: probe faces copied through a pixel buffer


DEMO_START = None
DEMO_LAKE = ((3376.0, 150.0, 2700.0), 0.0, -6.0)  # low over a lake, the hills behind
GALLERY_SPHERE = ((1820.0, 330.0, 3700.0), 10.0, -8.0)


def configs() -> list[Config]:
    rows: list[Config] = []
    for view, camera in (("demo start", DEMO_START), ("demo lake", DEMO_LAKE)):
        rows += [
            Config(view, "every feature off", "demo.toml", camera, features_off, baseline=True),
            Config(view, "planar reflection", "demo.toml", camera, only("planar")),
            Config(view, "planar + Fresnel", "demo.toml", camera, only("planar", "fresnel")),
            Config(view, "soft shores", "demo.toml", camera, only("shore")),
            Config(view, "as played (all three)", "demo.toml", camera, as_played),
            Config(view, "MSAA 4x alone", "demo.toml", camera, features_off, samples=4),
            Config(view, "as played + MSAA 4x", "demo.toml", camera, as_played, samples=4),
            Config(
                view,
                "3 planes, no reflection",
                "demo.toml",
                camera,
                _both(more_planes(3), only("fresnel", "shore")),
            ),
            Config(view, "3 planes, 3 reflections", "demo.toml", camera, more_planes(3)),
        ]
    view = "gallery sphere"
    rows += [
        Config(
            view,
            "no probe, water off",
            "gallery.toml",
            GALLERY_SPHERE,
            _both(no_probes, features_off),
            baseline=True,
        ),
        Config(view, "probe drawn once", "gallery.toml", GALLERY_SPHERE, _both(features_off)),
        Config(
            view,
            "probe, one face a frame",
            "gallery.toml",
            GALLERY_SPHERE,
            _both(features_off, probes_one_face),
        ),
        Config(
            view,
            "probe, every frame",
            "gallery.toml",
            GALLERY_SPHERE,
            _both(features_off, probes_every_frame),
        ),
        Config(
            view,
            "  same, pixel-buffer copies",
            "gallery.toml",
            GALLERY_SPHERE,
            _both(features_off, probes_every_frame),
            raw_gl=False,
        ),
        Config(
            view,
            "4 probes, each drawn once",
            "gallery.toml",
            GALLERY_SPHERE,
            _both(features_off, more_probes(4, "once")),
        ),
        Config(
            view,
            "4 probes, every frame",
            "gallery.toml",
            GALLERY_SPHERE,
            _both(features_off, more_probes(4)),
        ),
        Config(view, "as played (probe, 2 planes)", "gallery.toml", GALLERY_SPHERE, as_played),
    ]
    return rows


def _both(*edits: Edit) -> Edit:
    def edit(world: World) -> None:
        for step in edits:
            step(world)

    return edit


@dataclass
class Run:
    """One configuration, ready to draw frames."""

    config: Config
    ctx: moderngl.Context
    size: tuple[int, int]
    world: World
    resources: ResourceManager
    renderer: Renderer
    target: SceneTarget
    clock: SceneClock = field(default_factory=SceneClock)
    frames: list[float] = field(default_factory=list)
    work: list[float] = field(default_factory=list)
    offscreen: list[float] = field(default_factory=list)

    def frame(self, record: bool) -> None:
        work = time.process_time()
        start = time.perf_counter()
        self.world.process(self.clock)
        self.renderer.draw(self.world, self.target.framebuffer, self.size, self.clock.time)
        self.target.resolve()
        self.ctx.finish()
        end = time.perf_counter()
        if record:
            self.frames.append((end - start) * 1e3)
            self.work.append((time.process_time() - work) * 1e3)
            timings = self.renderer.pipeline.timings
            self.offscreen.append(sum(timings[n].cpu_ms for n in OFFSCREEN if n in timings))

    def release(self) -> None:
        self.target.release()
        self.renderer.release()
        self.resources.close()
        self.world.delete()


def open_run(ctx: moderngl.Context, config: Config, size: tuple[int, int]) -> Run:
    scene = load_scene(
        LEVELS / config.scene, asset_roots=[paths.ASSETS], shader_roots=[paths.SHADERS]
    )
    world = World()
    scene.instantiate(world)
    if config.camera is not None:
        camera = active_camera(world)
        position, yaw, pitch = config.camera
        camera.position = np.array(position, np.float32)
        camera.yaw, camera.pitch = yaw, pitch
    resources = ResourceManager(ctx, scene.finder(), [paths.SHADERS])
    preload(scene, resources)
    # Every feature's pass, whether or not the scene names it: the offscreen views first
    # (probes before mirrors), the depth copy after the sky.
    # The sun's shadow maps, if the scene has them, come before every other view.
    rest = [n for n in scene.passes or [] if n not in FEATURE_PASSES]
    first = [n for n in rest if n == "sun_shadows"]
    rest = [n for n in rest if n not in first]
    scene.passes = [*first, "reflection_probes", "planar_reflection", *rest, "scene_depth"]
    renderer = Renderer(ctx, resources, build_pipeline(scene))
    probes = renderer.pipeline.get("reflection_probes")
    probes.use_raw_gl = config.raw_gl  # type: ignore[attr-defined]
    for processor, priority in scene_systems(world, lambda: resources):
        world.add_processor(processor, priority)
    config.edit(world)
    samples = supported_samples(ctx, config.samples)
    target = SceneTarget(ctx, size, samples, load_raw_gl(ctx))
    run = Run(config, ctx, size, world, resources, renderer, target)
    run.clock.advance(30.0)
    return run


def bench_features(frames: int, size: tuple[int, int], rounds: int = 1) -> list[dict]:
    """Per configuration: the median over ``rounds`` of each round's median frame and work,
    and of each round's ratio to its view's baseline (measured in the same round)."""
    ctx = create_headless_context()
    runs: list[Run] = []
    try:
        for config in configs():
            runs.append(open_run(ctx, config, size))
        for run in runs:  # warm-up: programs, first uploads, the probes' first full draw
            for _ in range(3):
                run.frame(False)
        per_round: list[list[dict]] = []
        for _ in range(rounds):
            for run in runs:
                run.frames.clear()
                run.work.clear()
                run.offscreen.clear()
            done = 0
            while done < frames:
                n = min(BLOCK, frames - done)
                for run in runs:
                    for _ in range(n):
                        run.frame(True)
                done += n
            per_round.append(_round_rows(runs))
        rows = []
        for i, first in enumerate(per_round[0]):
            row = dict(first)
            for key in ("frame_ms", "work_ms", "offscreen_cpu_ms", "extra_ms", "ratio",
                        "work_ratio"):  # fmt: skip
                row[key] = statistics.median(r[i][key] for r in per_round)
            row["rounds"] = rounds
            rows.append(row)
        return rows
    finally:
        for run in runs:
            run.release()
        ctx.release()


def _round_rows(runs: list[Run]) -> list[dict]:
    rows = []
    for run in runs:
        rows.append(
            {
                "view": run.config.view,
                "config": run.config.label,
                "samples": run.target.samples,
                "frame_ms": statistics.median(run.frames),
                "work_ms": statistics.median(run.work),
                "offscreen_cpu_ms": statistics.median(run.offscreen),
                "drawn_bytes": run.resources.stats()["drawn_textures"]["bytes"],
                "baseline": run.config.baseline,
            }
        )
    for row in rows:
        base = next(r for r in rows if r["view"] == row["view"] and r["baseline"])
        row["extra_ms"] = row["frame_ms"] - base["frame_ms"]
        row["ratio"] = row["frame_ms"] / base["frame_ms"]
        row["work_ratio"] = row["work_ms"] / base["work_ms"]
    return rows


def _timed_ms(ctx: moderngl.Context, work: Callable[[], None], repeats: int) -> float:
    """Median milliseconds of ``work`` then ``ctx.finish()``, after one untimed run."""
    work()
    ctx.finish()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        work()
        ctx.finish()
        times.append((time.perf_counter() - start) * 1e3)
    return statistics.median(times)


def bench_copies(size: tuple[int, int], repeats: int = 15) -> list[dict]:
    """The copies the features make, each way they could be made, side by side.

    The depth copy for soft shores and the MSAA resolve: a raw ``glBlitFramebuffer`` of one
    buffer against moderngl's ``copy_framebuffer`` (colour and depth together). A probe
    face into its cube map: ``glCopyTexSubImage2D`` (one copy on the GPU), through a pixel
    buffer (two copies, still on the GPU), and a read-back to the CPU and an upload (which
    stalls a GPU's pipeline).
    """
    ctx = create_headless_context()
    raw = load_raw_gl(ctx)
    assert raw is not None, "raw GL is reachable through glcontext's loader here"
    made: list = []

    def keep(item):  # noqa: ANN001, ANN202
        made.append(item)
        return item

    rows: list[dict] = []

    def row(copy: str, how: str, work: Callable[[], None]) -> None:
        rows.append({"copy": copy, "how": how, "ms": _timed_ms(ctx, work, repeats)})

    try:
        for samples in (1, supported_samples(ctx, 4)):
            colour = keep(ctx.renderbuffer(size, 4, samples=samples))
            depth = keep(ctx.depth_renderbuffer(size, samples=samples))
            source = keep(ctx.framebuffer([colour], depth))
            source.clear(0.2, 0.3, 0.4, 1.0, depth=0.5)
            dest = keep(
                ctx.framebuffer([keep(ctx.texture(size, 4))], keep(ctx.depth_texture(size)))
            )
            what = f"{samples}x frame"

            def depth_only(s=source, d=dest) -> None:  # noqa: ANN001
                raw.blit(s, d, size, depth=True)

            def both(s=source, d=dest) -> None:  # noqa: ANN001
                ctx.copy_framebuffer(d, s)

            def colour_only(s=source, d=dest) -> None:  # noqa: ANN001
                raw.blit(s, d, size, depth=False)

            row(f"depth, {what}", "glBlitFramebuffer, depth only", depth_only)
            row(f"depth, {what}", "copy_framebuffer, colour + depth", both)
            if samples > 1:
                row(f"MSAA resolve, {what}", "glBlitFramebuffer, colour only", colour_only)
                row(f"MSAA resolve, {what}", "copy_framebuffer, colour + depth", both)
        for side in (128, 256, 512):
            face = keep(ctx.texture((side, side), 4))
            source = keep(ctx.framebuffer([face], keep(ctx.depth_renderbuffer((side, side)))))
            source.clear(0.1, 0.5, 0.9, 1.0)
            cube = keep(ctx.texture_cube((side, side), 4))
            pixels = keep(ctx.buffer(reserve=side * side * 4))

            def direct(s=source, c=cube, n=side) -> None:  # noqa: ANN001
                raw.copy_to_cube_face(s, c, 0, n, 0)

            def through_buffer(s=source, c=cube, b=pixels) -> None:  # noqa: ANN001
                s.read_into(b, components=4)
                c.write(0, b)

            def read_back(s=source, c=cube) -> None:  # noqa: ANN001
                c.write(0, s.read(components=4))

            what = f"probe face {side}^2"
            row(what, "glCopyTexSubImage2D", direct)
            row(what, "pixel buffer (on the GPU)", through_buffer)
            row(what, "read back to the CPU", read_back)
        return rows
    finally:
        for item in reversed(made):
            item.release()
        ctx.release()


def print_copies(rows: list[dict], size: tuple[int, int]) -> None:
    print(f"\nCopies the features make ({size[0]}x{size[1]} frames), medians, ms")
    for row in rows:
        print(f"  {row['copy']:<26}{row['how']:<36}{row['ms']:>8.3f}")


def print_features(rows: list[dict], size: tuple[int, int]) -> None:
    print(
        f"\nReflection features at {size[0]}x{size[1]}, medians (ms; of {rows[0].get('rounds', 1)} "
        "rounds' medians): frame = wall clock to "
        "ctx.finish() after the resolve, work = CPU of all threads; against the view with "
        "every feature off"
    )
    print(
        f"{'view':<16}{'configuration':<30}{'frame':>8}{'work':>8}{'+ms':>8}{'x':>6}"
        f"{'work x':>8}{'offscreen':>10}{'drawn MB':>9}"
    )
    last = None
    for row in rows:
        view = row["view"] if row["view"] != last else ""
        last = row["view"]
        print(
            f"{view:<16}{row['config']:<30}{row['frame_ms']:>8.1f}{row['work_ms']:>8.1f}"
            f"{row['extra_ms']:>+8.1f}{row['ratio']:>6.2f}{row['work_ratio']:>8.2f}"
            f"{row['offscreen_cpu_ms']:>10.1f}{row['drawn_bytes'] / 2**20:>9.1f}"
        )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=30, help="timed frames per round")
    parser.add_argument("--rounds", type=int, default=1, help="rounds; medians of their medians")
    parser.add_argument("--size", default="1280x720")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    w, h = (int(v) for v in args.size.split("x"))
    rows = bench_features(args.frames, (w, h), args.rounds)
    copies = bench_copies((w, h))
    print_features(rows, (w, h))
    print_copies(copies, (w, h))
    if args.json:
        result = {"size": [w, h], "features": rows, "copies": copies}
        args.json.write_text(json.dumps(result, indent=2))
        print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
