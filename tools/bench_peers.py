"""Benchmark Tarn's naive code against Panda3D's naive and tuned code, side by side.

Each engine runs in its own process (a child of this one, so neither warms the other's
caches or shares its GL state), round after round with the variants' order rotated each
round, so a change in the machine's load hits them all alike; the figure is the median
over rounds of each child's median frame. Workloads (issue 22):

- ``static``: 10,000 lit cubes (2 units, the ``front`` layout of ``bench_entities.py``: all
  in view), one point light and an ambient term;
- ``moving``: the same cubes, every one moved from Python each frame;
- ``startup``: process start to a first PNG of one lit cube (the child's wall clock).

Variants: ``tarn`` (one entity per cube, the default pipeline: what a user writes first),
``panda_naive`` (one NodePath per cube), ``panda_flatten`` (``clearModelNodes`` +
``flattenStrong``: static only), ``panda_instanced`` (one cube, ``setInstanceCount`` and a
GLSL shader reading offsets and colours from a buffer texture, rewritten with numpy when
moving). Every child saves its last frame; the table gives the mean |difference| from
Tarn's picture, in levels of 255 (Panda3D's fixed function lights per vertex, Tarn per
pixel, so the cubes' shading differs a little by design).

Panda3D offscreen, headless: ``window-type offscreen`` with ``load-display p3headlessgl``
(EGL; it warns that the default EGL display failed and then opens a device display, and
reports ``/dev/input`` errors: harmless). A frame is timed to ``glFinish`` through
``libOpenGL.so.0`` (the context Panda3D leaves current), Tarn's to ``ctx.finish()``.

    pip install -e '.[bench]'
    python tools/bench_peers.py [--sizes 640x360,64x36] [--workloads static,moving,startup]
                                [--rounds 3] [--frames 20] [--count 10000] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
VARIANTS = {
    "static": ("tarn", "panda_naive", "panda_flatten", "panda_instanced"),
    "moving": ("tarn", "panda_naive", "panda_instanced"),
    "startup": ("tarn", "panda_naive"),
}
AMBIENT = (0.18, 0.18, 0.2)
LIGHT = (0.0, 400.0, 0.0)  # Tarn's coordinates (y up); Panda3D's are (x, -z, y)


def panda_point(point: Any) -> tuple[float, float, float]:
    """Tarn's right-handed y-up point in Panda3D's right-handed z-up space."""
    return (float(point[0]), float(-point[2]), float(point[1]))


# ---- children ------------------------------------------------------------------------


def scene_layout(count: int) -> tuple[np.ndarray, np.ndarray, Any]:
    """The cubes' positions and colours and the camera, as bench_entities.py makes them."""
    sys.path.insert(0, str(ROOT / "tools"))
    import bench_entities

    positions, camera = bench_entities.layout(count, "front")
    rng = np.random.default_rng(3)
    colours = rng.uniform(0.3, 1.0, (count, 4))
    colours[:, 3] = 1.0
    return positions, colours, camera


def lift(frame: int) -> float:
    return float(np.sin(frame * 0.3)) * 2.0


def run_tarn(args: argparse.Namespace) -> dict[str, Any]:
    """Tarn as a user writes it: an entity per cube, the default pipeline."""
    sys.path.insert(0, str(ROOT))
    from engine.components import Camera, Light, Material, Mesh, Transform
    from engine.headless import create_headless_context
    from engine.render.pipeline import Pipeline
    from engine.render.target import OffscreenTarget
    from engine.renderer import Renderer
    from engine.resources.finder import AssetFinder
    from engine.resources.manager import ResourceManager
    from engine.world import World
    from game import paths

    size = args.size
    count = 1 if args.workload == "startup" else args.count
    positions, colours, camera = scene_layout(max(count, 1))
    if args.workload == "startup":
        positions[:] = 0.0
        camera = Camera(position=(0.0, 3.0, 8.0), pitch=-20.0)
    ctx = create_headless_context()
    world = World()
    world.create_entity(camera)
    world.create_entity(Light(position=LIGHT, radius=1e6))
    transforms = []
    for position, colour in zip(positions, colours, strict=True):
        transform = Transform(position, (0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
        transforms.append(transform)
        world.create_entity(transform, Mesh("cube"), Material("lit", colour=tuple(colour)))
    resources = ResourceManager(ctx, AssetFinder([paths.ASSETS]), [paths.SHADERS])
    renderer = Renderer(ctx, resources, Pipeline.build())
    target = OffscreenTarget(ctx, size)
    frames = 1 if args.workload == "startup" else args.frames + 3
    base_y = positions[:, 1].tolist()
    times = []
    for frame in range(frames):
        start = time.perf_counter()
        if args.workload == "moving":
            up = lift(frame)
            for transform, y in zip(transforms, base_y, strict=True):
                transform.position[1] = y + up
        renderer.draw(world, target.framebuffer, size, float(frame))
        ctx.finish()
        times.append(time.perf_counter() - start)
    target.read_image().save(args.png)
    return {"frame_ms": statistics.median(times[3:] or times) * 1e3}


def cube_geom(name: str) -> Any:
    """Tarn's cube (24 vertices, a normal per face) as a Panda3D GeomNode."""
    sys.path.insert(0, str(ROOT))
    from panda3d.core import Geom, GeomNode, GeomTriangles, GeomVertexData, GeomVertexFormat

    from engine.resources import meshes

    cube = meshes.cube()
    data = GeomVertexData(name, GeomVertexFormat.getV3n3(), Geom.UHStatic)
    data.uncleanSetNumRows(cube.vertex_count)
    block = np.empty((cube.vertex_count, 6), dtype=np.float32)
    block[:, 0:3] = np.stack([panda_point(p) for p in cube.positions])
    block[:, 3:6] = np.stack([panda_point(n) for n in cube.normals])
    memoryview(data.modifyArray(0)).cast("B")[:] = block.tobytes()
    triangles = GeomTriangles(Geom.UHStatic)
    assert cube.indices is not None
    for a, b, c in cube.indices.reshape(-1, 3).tolist():
        triangles.addVertices(a, b, c)
    geom = Geom(data)
    geom.addPrimitive(triangles)
    node = GeomNode(name)
    node.addGeom(geom)
    return node


INSTANCED_VS = """#version 330
uniform mat4 p3d_ModelViewProjectionMatrix;
uniform samplerBuffer u_instances;  // two texels an instance: offset, colour
in vec4 p3d_Vertex;
in vec3 p3d_Normal;
out vec3 v_world;
out vec3 v_normal;
out vec4 v_colour;
void main() {
    vec3 world = p3d_Vertex.xyz + texelFetch(u_instances, gl_InstanceID * 2).xyz;
    v_colour = texelFetch(u_instances, gl_InstanceID * 2 + 1);
    v_world = world;
    v_normal = p3d_Normal;
    gl_Position = p3d_ModelViewProjectionMatrix * vec4(world, 1.0);
}
"""
INSTANCED_FS = """#version 330
uniform vec3 u_light;
uniform vec3 u_eye;
in vec3 v_world;
in vec3 v_normal;
in vec4 v_colour;
out vec4 f_colour;
void main() {
    vec3 n = normalize(v_normal);
    vec3 l = normalize(u_light - v_world);
    float lambert = max(dot(l, n), 0.0);
    vec3 h = normalize(l + normalize(u_eye - v_world));
    float spec = lambert > 0.0 ? pow(max(dot(h, n), 0.0), 32.0) : 0.0;
    f_colour = vec4(v_colour.rgb * vec3(0.18, 0.18, 0.2) + v_colour.rgb * lambert
                    + vec3(spec * 0.25), 1.0);
}
"""


def panda_base(size: tuple[int, int]) -> Any:
    """A headless Panda3D ShowBase drawing into an offscreen buffer through EGL."""
    from panda3d.core import loadPrcFileData

    loadPrcFileData(
        "",
        f"window-type offscreen\nwin-size {size[0]} {size[1]}\nload-display p3headlessgl\n"
        "audio-library-name null\nsync-video false\nframebuffer-multisample false\n",
    )
    from direct.showbase.ShowBase import ShowBase

    return ShowBase()


def panda_camera(base: Any, camera: Any, size: tuple[int, int]) -> None:
    """Place Panda3D's camera as Tarn's: same position, pitch, vertical field of view."""
    import math

    base.camLens.setNearFar(float(camera.near), float(camera.far))
    aspect = size[0] / size[1]
    vertical = math.radians(float(camera.fov))
    horizontal = math.degrees(2.0 * math.atan(math.tan(vertical / 2.0) * aspect))
    base.camLens.setFov(horizontal, float(camera.fov))
    base.cam.setPos(*panda_point(camera.position))
    base.cam.setHpr(float(camera.yaw), float(camera.pitch), 0.0)
    base.disableMouse()


def panda_lights(base: Any) -> None:
    from panda3d.core import AmbientLight, Material, PointLight

    sun = base.render.attachNewNode(PointLight("light"))
    sun.setPos(*panda_point(LIGHT))
    base.render.setLight(sun)
    ambient = base.render.attachNewNode(AmbientLight("ambient"))
    ambient.node().setColor((*AMBIENT, 1.0))
    base.render.setLight(ambient)
    material = Material()
    material.setSpecular((0.25, 0.25, 0.25, 1.0))
    material.setShininess(32.0)
    base.render.setMaterial(material)


def run_panda(args: argparse.Namespace) -> dict[str, Any]:
    """Panda3D naive (a NodePath a cube), flattened, or hand-instanced."""
    import ctypes

    from panda3d.core import Filename

    size = args.size
    startup = args.workload == "startup"
    count = 1 if startup else args.count
    positions, colours, camera = scene_layout(max(count, 1))
    if startup:
        sys.path.insert(0, str(ROOT))
        from engine.components import Camera

        positions[:] = 0.0
        camera = Camera(position=(0.0, 3.0, 8.0), pitch=-20.0)
    base = panda_base(size)
    base.setBackgroundColor(0.0, 0.0, 0.0, 1.0)
    panda_camera(base, camera, size)
    panda_lights(base)
    cube = cube_geom("cube")
    nodes: list[Any] = []
    update = None
    if args.variant == "panda_instanced":
        update = instanced_cubes(base, cube, positions, colours, camera)
    else:
        parent = base.render.attachNewNode("cubes")
        for position, colour in zip(positions, colours, strict=True):
            node = parent.attachNewNode(cube.makeCopy())
            node.setPos(*panda_point(position))
            node.setColor(*colour)
            nodes.append(node)
        if args.variant == "panda_flatten":
            parent.clearModelNodes()
            parent.flattenStrong()
    gl = ctypes.CDLL("libOpenGL.so.0")
    frames = 1 if startup else args.frames + 3
    base_z = [node.getZ() for node in nodes]
    times = []
    for frame in range(frames):
        start = time.perf_counter()
        if args.workload == "moving":
            up = lift(frame)
            if update is not None:
                update(up)
            else:
                for node, z in zip(nodes, base_z, strict=True):
                    node.setZ(z + up)
        base.graphicsEngine.renderFrame()
        gl.glFinish()
        times.append(time.perf_counter() - start)
    base.graphicsEngine.renderFrame()  # the screenshot reads the frame last flipped
    base.win.saveScreenshot(Filename.fromOsSpecific(str(args.png)))
    renderer = base.win.getGsg().getDriverRenderer()
    return {"frame_ms": statistics.median(times[3:] or times) * 1e3, "renderer": renderer}


def instanced_cubes(
    base: Any, cube: Any, positions: np.ndarray, colours: np.ndarray, camera: Any
) -> Any:
    """One cube drawn ``len(positions)`` times; returns a function moving them all by dz."""
    from panda3d.core import GeomEnums, OmniBoundingVolume, Shader, Texture

    count = len(positions)
    records = np.zeros((count, 2, 4), dtype=np.float32)
    records[:, 0, :3] = np.stack([panda_point(p) for p in positions])
    records[:, 1] = colours
    texture = Texture("instances")
    texture.setupBufferTexture(count * 2, Texture.T_float, Texture.F_rgba32, GeomEnums.UH_dynamic)
    texture.setRamImage(records.tobytes())
    node = base.render.attachNewNode(cube)
    node.setInstanceCount(count)
    node.node().setBounds(OmniBoundingVolume())  # one cube's bounds would cull the rest
    node.node().setFinal(True)
    node.setShader(Shader.make(Shader.SL_GLSL, INSTANCED_VS, INSTANCED_FS))
    node.setShaderInput("u_instances", texture)
    node.setShaderInput("u_light", panda_point(LIGHT))
    node.setShaderInput("u_eye", panda_point(camera.position))
    base_z = records[:, 0, 2].copy()

    def move(up: float) -> None:
        records[:, 0, 2] = base_z + up
        memoryview(texture.modifyRamImage()).cast("B")[:] = records.tobytes()

    return move


def child_main(args: argparse.Namespace) -> int:
    start = time.perf_counter()
    result = run_tarn(args) if args.variant == "tarn" else run_panda(args)
    result["process_s"] = time.perf_counter() - start
    print("RESULT " + json.dumps(result), flush=True)
    return 0


# ---- the parent ----------------------------------------------------------------------


def run_child(
    variant: str, workload: str, size: tuple[int, int], args: argparse.Namespace, png: Path
) -> dict[str, Any]:
    command = [
        sys.executable, str(Path(__file__).resolve()), "--child", variant,
        "--workload", workload, "--size", f"{size[0]}x{size[1]}",
        "--frames", str(args.frames), "--count", str(args.count), "--png", str(png),
    ]  # fmt: skip
    start = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, timeout=600, cwd=ROOT)
    wall = time.perf_counter() - start
    lines = [line for line in done.stdout.splitlines() if line.startswith("RESULT ")]
    if done.returncode != 0 or not lines:
        raise RuntimeError(
            f"{variant} {workload} failed ({done.returncode}): {done.stderr[-2000:]}"
        )
    result = json.loads(lines[-1][len("RESULT ") :])
    result["wall_s"] = wall
    return result


def picture_difference(a: Path, b: Path) -> float:
    """Mean |difference| of two pictures, levels of 255 (RGB)."""
    from PIL import Image

    one = np.asarray(Image.open(a).convert("RGB"), dtype=np.float64)
    two = np.asarray(Image.open(b).convert("RGB"), dtype=np.float64)
    if one.shape != two.shape:
        return float("nan")
    return float(np.abs(one - two).mean())


def bench(args: argparse.Namespace, folder: Path) -> list[dict[str, Any]]:
    rows = []
    for size in args.sizes:
        for workload in args.workloads:
            variants = list(VARIANTS[workload])
            figures: dict[str, list[float]] = {v: [] for v in variants}
            for round_index in range(args.rounds):
                shift = round_index % len(variants)
                for variant in variants[shift:] + variants[:shift]:
                    png = folder / f"{workload}-{size[0]}x{size[1]}-{variant}.png"
                    result = run_child(variant, workload, size, args, png)
                    figure = result["wall_s"] * 1e3 if workload == "startup" else result["frame_ms"]
                    figures[variant].append(figure)
            tarn_png = folder / f"{workload}-{size[0]}x{size[1]}-tarn.png"
            tarn = statistics.median(figures["tarn"])
            for variant in variants:
                png = folder / f"{workload}-{size[0]}x{size[1]}-{variant}.png"
                median = statistics.median(figures[variant])
                rows.append(
                    {
                        "size": f"{size[0]}x{size[1]}",
                        "workload": workload,
                        "variant": variant,
                        "ms": median,
                        "runs": figures[variant],
                        "ratio_to_tarn": median / tarn,
                        "picture_diff": picture_difference(png, tarn_png),
                        "png": str(png),
                    }
                )
    return rows


def print_table(rows: list[dict[str, Any]]) -> None:
    print(f"{'size':>8} {'workload':<8} {'variant':<16} {'ms':>9} {'/ tarn':>7} {'diff':>6}")
    for row in rows:
        print(
            f"{row['size']:>8} {row['workload']:<8} {row['variant']:<16} {row['ms']:>9.2f} "
            f"{row['ratio_to_tarn']:>7.2f} {row['picture_diff']:>6.2f}"
        )


def parse_size(text: str) -> tuple[int, int]:
    width, height = text.lower().split("x")
    return int(width), int(height)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", default="640x360,64x36")
    parser.add_argument("--workloads", default="static,moving,startup")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--frames", type=int, default=20)
    parser.add_argument("--count", type=int, default=10_000)
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--out", type=Path, default=None, help="folder for the pictures")
    parser.add_argument("--child", default=None, help=argparse.SUPPRESS)
    parser.add_argument("--workload", default="static", help=argparse.SUPPRESS)
    parser.add_argument("--size", default="64x36", help=argparse.SUPPRESS)
    parser.add_argument("--png", type=Path, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        args.variant, args.size = args.child, parse_size(args.size)
        return child_main(args)
    args.sizes = [parse_size(s) for s in args.sizes.split(",")]
    args.workloads = args.workloads.split(",")
    with tempfile.TemporaryDirectory() as scratch:
        folder = args.out or Path(scratch)
        folder.mkdir(parents=True, exist_ok=True)
        rows = bench(args, folder)
    print(f"medians of {args.rounds} rounds, {args.frames} frames each, {os.cpu_count()} CPUs")
    print_table(rows)
    if args.json:
        args.json.write_text(json.dumps({"rows": rows}, indent=2))
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
