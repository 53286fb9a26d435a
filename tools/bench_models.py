"""Model loading time: Tarn's own glTF and OBJ readers beside the libraries they replace.

For each file: Tarn's reader (``engine.resources.models.load_model``: parse, check, decode,
compute tangents), ``trimesh.load`` (the whole decode, no tangents) and, for glTF,
``pygltflib``'s parse alone (JSON into its dataclasses; it decodes no accessor), run
alternately in one process, medians of ``--runs``. The libraries are measured only if
installed (``pip install trimesh pygltflib``); Tarn needs neither. Files: the committed
gallery models, generated OBJ grids at 1x, 10x and 100x (to see how cost grows), and any
``--file`` given (a real model: ``--file PATH``, relative to its folder).

    python tools/bench_models.py [--runs 5] [--file PATH ...] [--json PATH]
        [--characters 1,100] [--corpus ../shared/corpus]

Then, if the shared corpus is there, the engine's CPU cost a frame of animating and
skinning that many CesiumMan (the animation and skin systems; the skinning itself runs
on the GPU).

``--shading`` (headless GL) adds the gallery scene's frame with its models drawn by ``lit``
against the same scene with every model ``shading = "pbr"`` (the pbr pass, lit by the
sky's baked light), alternating frame by frame, timed to ``ctx.finish()``; and the
image-based light's bake of a 512² cube map (irradiance, prefiltered chain) against the
BRDF table's, medians of ``--runs``.
"""

from __future__ import annotations

import argparse
import functools
import json
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

REPO_ROOT = Path(__file__).resolve().parent.parent
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

from engine.resources.finder import AssetFinder  # noqa: E402
from engine.resources.models import load_model  # noqa: E402


def grid_obj(path: Path, cells: int) -> Path:
    """A ``cells`` x ``cells`` quad grid written as v/vt/vn corners (2 triangles a cell)."""
    ii, jj = np.meshgrid(np.arange(cells + 1), np.arange(cells + 1))
    v = np.stack([ii.ravel(), np.sin(ii.ravel() * 0.1) * jj.ravel() * 0.01, jj.ravel()], 1)
    lines = [f"v {x:.5f} {y:.5f} {z:.5f}" for x, y, z in v]
    uv = zip(ii.ravel() / cells, jj.ravel() / cells, strict=True)
    lines += [f"vt {a:.5f} {b:.5f}" for a, b in uv]
    lines.append("vn 0 1 0")
    corner = (np.arange(cells)[:, None] * (cells + 1) + np.arange(cells)[None, :]).ravel() + 1
    for a in corner.tolist():
        b, c, d = a + 1, a + cells + 2, a + cells + 1
        lines.append(f"f {a}/{a}/1 {b}/{b}/1 {c}/{c}/1 {d}/{d}/1")
    path.write_text("\n".join(lines) + "\n")
    return path


def median_ms(work: Callable[[], object], runs: int) -> float:
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        work()
        times.append(time.perf_counter() - start)
    return statistics.median(times) * 1e3


def contenders(root: Path, name: str) -> dict[str, Callable[[], object]]:
    out: dict[str, Callable[[], object]] = {}
    finder = AssetFinder([root])
    path = root / name
    out["tarn"] = lambda: load_model(finder, name)
    try:
        import trimesh

        out["trimesh"] = lambda: trimesh.load(str(path), process=False, force="scene")
    except ImportError:
        pass
    if path.suffix.lower() in (".gltf", ".glb"):
        try:
            import pygltflib

            data = path.read_bytes()
            if path.suffix.lower() == ".glb":
                out["pygltflib parse"] = lambda: pygltflib.GLTF2.load_from_bytes(data)
            else:
                out["pygltflib parse"] = lambda: pygltflib.GLTF2.from_json(data.decode())
        except ImportError:
            pass
    return out


class _CpuResources:
    """What the model, animation and skin systems need of a resource manager, without GL:
    the benchmark measures the engine's CPU work, and keeps the palettes as arrays."""

    def __init__(self, root: Path) -> None:
        self.finder = AssetFinder([root])
        self.cache: dict[str, object] = {}
        self.model_revision = 0

    def model(self, name: str) -> object:
        if name not in self.cache:
            self.cache[name] = load_model(self.finder, name)
        return self.cache[name]

    def model_generation(self, name: str) -> int:
        return 0

    def joint_palette(self, key: str, rows: np.ndarray) -> None:
        np.ascontiguousarray(rows, dtype=np.float32).tobytes()  # what the upload copies

    def release_palette(self, key: str) -> None:
        pass


def character_rows(corpus: Path, counts: list[int], frames: int) -> list[dict[str, object]]:
    """Engine CPU ms a frame to animate and skin ``count`` CesiumMan (systems only).

    The animation and skin systems' numpy work plus the palette copy the upload makes;
    the GPU's vertex skinning is not in it.
    """
    from engine.animation import AnimationSystem
    from engine.clock import SceneClock
    from engine.components import Animation, Model, Transform
    from engine.model_system import ModelSystem
    from engine.skinning import SkinSystem
    from engine.world import World

    man = "khronos/CesiumMan/glTF-Binary/CesiumMan.glb"
    rows: list[dict[str, object]] = []
    for count in counts:
        world = World()
        world.activate()
        resources = _CpuResources(corpus)
        get: Any = functools.partial(lambda r: r, resources)  # one world's resources
        spawner = ModelSystem(world, get)
        player = AnimationSystem(world, get, spawner)
        skins = SkinSystem(world, get, spawner)
        for i in range(count):
            world.create_entity(Transform((i * 2.0, 0, 0)), Model(man), Animation(time=i * 0.1))
        spawner.process()
        times = []
        for frame in range(frames):
            start = time.perf_counter()
            player.process(SceneClock(time=frame / 60.0))
            skins.process()
            times.append(time.perf_counter() - start)
        rows.append({"characters": count, "ms a frame": statistics.median(times) * 1e3})
        world.delete()
    return rows


def pbr_gallery(folder: Path) -> Path:
    """The gallery scene with every model drawn by the pbr pass (a copy beside it)."""
    source = REPO_ROOT / "game" / "levels" / "gallery.toml"
    text = source.read_text()
    text = text.replace('"terrain", "lit",', '"terrain", "lit", "pbr",', 1)
    text = text.replace("model = { source = ", 'model = { shading = "pbr", source = ')
    copy = folder / "gallery_pbr.toml"
    copy.write_text(text)
    return copy


class _SceneFrames:
    """One scene open headless, drawn a frame at a time (what render_still does, looped)."""

    def __init__(self, ctx: Any, scene_path: Path, size: tuple[int, int]) -> None:
        from engine.plugins import discover_plugins
        from engine.render.target import OffscreenTarget
        from engine.scene.runtime import build_pipeline, preload
        from engine.session import Session
        from engine.world import World
        from game.still import StillOptions, setup_scene

        options = StillOptions(scene=scene_path, size=size, time=3.0, msaa=1)
        plugins = discover_plugins()
        self.world = World()
        self.session = Session(self.world, plugins)
        scene = plugins.loader(options.asset_roots, options.shader_roots).load(scene_path)
        finder = scene.finder()
        pipeline = build_pipeline(scene, plugins.passes, overlays=False)
        setup_scene(self.world, scene, finder, options)
        self.session.set_scene(scene)
        self.session.open(
            ctx, finder, options.shader_roots, pipeline, fly_camera=False,
            prepare=lambda resources: preload(scene, resources),
        )  # fmt: skip
        self.session.clock.time = options.time
        self.session.update(0.0)
        self.ctx, self.size = ctx, size
        self.target = OffscreenTarget(ctx, size)

    def frame_ms(self) -> float:
        start = time.perf_counter()
        self.session.draw(self.target.framebuffer, self.size)
        self.ctx.finish()
        return (time.perf_counter() - start) * 1e3

    def close(self) -> None:
        self.target.release()
        self.session.close()
        self.world.delete()


def shading_rows(runs: int, size: tuple[int, int] = (640, 360)) -> dict[str, float]:
    """Median frame ms of the gallery drawn by lit and by pbr, and the IBL bakes' ms."""
    from engine.headless import create_headless_context

    ctx = create_headless_context()
    with tempfile.TemporaryDirectory() as folder:
        gallery = REPO_ROOT / "game" / "levels" / "gallery.toml"
        stages = {"lit": _SceneFrames(ctx, gallery, size)}
        stages["pbr"] = _SceneFrames(ctx, pbr_gallery(Path(folder)), size)
        try:
            for stage in stages.values():
                stage.frame_ms()  # compiles, bakes the sky's light, draws the shadow maps
                stage.frame_ms()
            times: dict[str, list[float]] = {name: [] for name in stages}
            for _ in range(max(runs, 3) * 4):  # alternate: the machine's load hits both
                for name, stage in stages.items():
                    times[name].append(stage.frame_ms())
            out = {f"gallery frame, {n} ms": statistics.median(t) for n, t in times.items()}
            out.update(ibl_bake_ms(ctx, stages["pbr"].session, Path(folder), runs))
        finally:
            for stage in stages.values():
                stage.close()
    ctx.release()
    return out


def ibl_bake_ms(ctx: Any, session: Any, folder: Path, runs: int) -> dict[str, float]:
    """Median ms to bake a 512² cube map's light, and to make the BRDF table, on the GPU."""
    from PIL import Image

    faces = folder / "cubemaps" / "big"
    faces.mkdir(parents=True)
    rng = np.random.default_rng(7)
    for face in ("px", "nx", "py", "ny", "pz", "nz"):
        pixels = rng.integers(0, 256, (512, 512, 3), dtype=np.uint8)
        Image.fromarray(pixels).save(faces / f"{face}.png")
    from engine.resources.finder import AssetFinder as Finder
    from engine.resources.manager import ResourceManager

    resources = ResourceManager(ctx, Finder([folder]), [REPO_ROOT / "shaders"])
    try:
        source = resources.cubemap("cubemaps/big")
        baker = resources._ibl_baker()  # the manager's own baker, timed bake by bake
        maps = baker.new_maps()
        for name in ("ibl_irradiance", "ibl_prefilter", "ibl_brdf"):
            resources.program(name)  # compiled once at start-up, not part of a bake

        def bake() -> None:
            baker.bake(source, srgb=True, into=maps)
            ctx.finish()

        def table() -> None:
            baker.brdf_lut().release()
            ctx.finish()

        bake_ms = median_ms(bake, max(runs, 3))
        table_ms = median_ms(table, max(runs, 3))
        maps.release()
    finally:
        resources.close()
    return {"IBL bake of a 512² cube, ms": bake_ms, "BRDF table (once), ms": table_ms}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--file", type=Path, action="append", default=[])
    parser.add_argument("--json", type=Path)
    parser.add_argument(
        "--characters",
        default="1,100",
        help="animated skinned CesiumMan counts to time (comma separated; empty: none)",
    )
    parser.add_argument(
        "--corpus", type=Path, default=REPO_ROOT.parent.parent / "shared" / "corpus"
    )
    parser.add_argument(
        "--shading", action="store_true", help="also time pbr against lit and the IBL bake (GL)"
    )
    args = parser.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        assets = REPO_ROOT / "assets"
        files = [(assets, f"models/{n}") for n in ("boat.gltf", "crate.glb", "rock.obj")]
        for n in (16, 51, 162):
            files.append((Path(folder), grid_obj(Path(folder) / f"grid{n}.obj", n).name))
        files += [(f.resolve().parent, f.name) for f in args.file]
        for root, name in files:
            path = root / name
            model = load_model(AssetFinder([root]), name)
            work = contenders(root, name)
            timings: dict[str, list[float]] = {name: [] for name in work}
            for _ in range(args.runs):  # alternate, so drift on a shared machine hits all
                for name, job in work.items():
                    timings[name].append(median_ms(job, 1))
            row = {
                "file": path.name,
                "bytes": path.stat().st_size,
                "triangles": model.triangle_count(),
                **{name: statistics.median(ts) for name, ts in timings.items()},
            }
            rows.append(row)
    names = sorted({k for r in rows for k in r} - {"file", "bytes", "triangles"}, key=len)
    print(f"{'file':28} {'KB':>8} {'triangles':>10} " + " ".join(f"{n + ' ms':>18}" for n in names))
    for r in rows:
        cells = " ".join(f"{r[n]:18.1f}" if n in r else f"{'-':>18}" for n in names)
        print(f"{r['file']:28} {r['bytes'] / 1024:8.0f} {r['triangles']:10d} {cells}")
    counts = [int(c) for c in args.characters.split(",") if c.strip()]
    characters = []
    if counts and (args.corpus / "khronos" / "CesiumMan").is_dir():
        characters = character_rows(args.corpus, counts, frames=max(10, args.runs * 4))
        print(f"\n{'animated skinned CesiumMan':28} {'engine CPU ms a frame':>22}")
        for c in characters:
            print(f"{c['characters']:28} {c['ms a frame']:22.2f}")
    shading: dict[str, float] = {}
    if args.shading:
        shading = shading_rows(args.runs)
        print()
        for label, ms in shading.items():
            print(f"{label:36} {ms:10.1f}")
    if args.json:
        report = {"loads": rows, "characters": characters, "shading": shading}
        args.json.write_text(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
