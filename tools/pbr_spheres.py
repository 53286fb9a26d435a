"""Metal and roughness spheres (a glTF file) and a small headless stage that draws them
with the pbr pass: the docs' picture, the pbr tests and the benchmark share them."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import moderngl
import numpy as np
from PIL import Image

from engine.clock import SceneClock
from engine.components import Camera, Light, Model, Skybox, Sun, Transform
from engine.render.pipeline import Pipeline
from engine.render.target import OffscreenTarget
from engine.renderer import Renderer
from engine.resources.finder import AssetFinder
from engine.resources.manager import ResourceManager
from engine.systems import scene_systems
from engine.world import World
from game import paths
from tools.model_files import GltfBuilder, Primitive

ROUGHNESS = (0.0, 0.25, 0.5, 0.75, 1.0)
GOLD = (1.0, 0.78, 0.45, 1.0)  # linear base colour of the docs' spheres


def sphere(radius: float = 1.0, rings: int = 24, segments: int = 48) -> Primitive:
    """A UV sphere, counter-clockwise outside, with tangents along +u."""
    v = np.linspace(0.0, 1.0, rings + 1)
    u = np.linspace(0.0, 1.0, segments + 1)
    uu, vv = np.meshgrid(u, v)
    theta, phi = vv * np.pi, uu * 2.0 * np.pi
    normals = np.stack(
        [np.sin(theta) * np.cos(phi), np.cos(theta), -np.sin(theta) * np.sin(phi)], axis=-1
    ).reshape(-1, 3)
    tangents = np.stack([-np.sin(phi), np.zeros_like(phi), -np.cos(phi), np.ones_like(phi)], -1)
    cols = segments + 1
    r, c = np.meshgrid(np.arange(rings), np.arange(segments), indexing="ij")
    a = (r * cols + c).ravel()
    quads = np.stack([a, a + cols, a + cols + 1, a, a + cols + 1, a + 1], axis=1)
    return Primitive(
        (normals * radius).astype(np.float32),
        quads.astype(np.uint32).ravel(),
        normals.astype(np.float32),
        np.stack([uu, vv], -1).reshape(-1, 2).astype(np.float32),
        tangents=tangents.reshape(-1, 4).astype(np.float32),
    )


def write_spheres(
    path: Path,
    colour: Sequence[float] = (1.0, 1.0, 1.0, 1.0),
    metals: Sequence[float] = (1.0, 0.0),
    roughness: Sequence[float] = ROUGHNESS,
    spacing: float = 2.4,
) -> Path:
    """A row of spheres per metallic value, roughness rising to the right (a .glb)."""
    g = GltfBuilder()
    shape = sphere()
    nodes = []
    mesh: int | None = None
    for row, metal in enumerate(metals):
        for col, rough in enumerate(roughness):
            material = g.material(f"m{metal}r{rough}", colour, metallic=metal, roughness=rough)
            if mesh is None:
                shape.material = material
                mesh = g.mesh([shape])
                this = mesh
            else:  # the same accessors with another material: one copy of the vertices
                primitive = {**g.doc["meshes"][mesh]["primitives"][0], "material": material}
                g.doc["meshes"].append({"primitives": [primitive]})
                this = len(g.doc["meshes"]) - 1
            x = (col - (len(roughness) - 1) / 2) * spacing
            y = ((len(metals) - 1) / 2 - row) * spacing
            nodes.append(g.node(f"s{row}{col}", this, translation=(x, y, 0.0)))
    g.scene(nodes)
    path.parent.mkdir(parents=True, exist_ok=True)
    return g.write_glb(path)


class SphereStage:
    """A world with a sky, a camera, the spheres' model and the passes that draw them."""

    def __init__(
        self,
        ctx: moderngl.Context,
        model: Path,
        sky: str = "cubemaps/sky",
        size: tuple[int, int] = (480, 240),
        passes: Sequence[str] = ("skybox", "pbr"),
        shading: str = "pbr",
        roots: Sequence[Path] = (),
        program: str = "",
        lights: bool = True,
        distance: float = 9.0,
    ) -> None:
        self.size = size
        self.world = World()
        finder = AssetFinder([model.parent, *roots, paths.ROOT / "assets"])
        self.resources = ResourceManager(ctx, finder, [paths.ROOT / "shaders"])
        self.renderer = Renderer(ctx, self.resources, Pipeline.build(list(passes)))
        self.target = OffscreenTarget(ctx, size)
        for processor, priority in scene_systems(self.world, lambda: self.resources):
            self.world.add_processor(processor, priority)
        self.world.create_entity(Skybox(cubemap=sky))
        aspect = size[0] / size[1]
        self.world.create_entity(
            Camera(position=(0.0, 0.0, distance), fov=40.0 if aspect > 1.5 else 55.0)
        )
        if lights:
            self.world.create_entity(Sun(direction=(-0.4, -0.6, -0.7), intensity=1.0))
            self.world.create_entity(Light(position=(4.0, 4.0, 6.0), radius=30.0))
        model_component = Model(source=model.name, shading=shading, program=program)
        self.world.create_entity(Transform(), model_component)

    def draw(self, t: float = 0.0) -> np.ndarray:
        self.world.process(SceneClock(time=t))
        self.renderer.draw(self.world, self.target.framebuffer, self.size, t)
        return self.target.read_pixels()

    def close(self) -> None:
        self.target.release()
        self.renderer.release()
        self.resources.close()
        self.world.delete()


def render_spheres(ctx: moderngl.Context, folder: Path, size: tuple[int, int]) -> Image.Image:
    """The docs' picture: gold-white metal (top) and white plastic (bottom) by roughness."""
    model = write_spheres(folder / "spheres.glb", colour=GOLD)
    stage = SphereStage(ctx, model, size=size)
    try:
        return Image.fromarray(stage.draw())
    finally:
        stage.close()


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("out", type=Path, help="the PNG to write")
    parser.add_argument("--size", type=int, nargs=2, default=(480, 240))
    args = parser.parse_args(argv)
    import tempfile

    from engine.headless import create_headless_context

    ctx = create_headless_context()
    with tempfile.TemporaryDirectory() as folder:
        render_spheres(ctx, Path(folder), tuple(args.size)).save(args.out)
    ctx.release()


if __name__ == "__main__":
    main()
