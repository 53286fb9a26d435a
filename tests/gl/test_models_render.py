"""Models drawn by the lit pass (headless GL): a generated glTF (embedded and .glb) and OBJ
cube cover exactly the built-in cube's pixels; textures and vertex colours show; two
entities of one file are one instanced batch; the file hot-reloads in place."""

from __future__ import annotations

import io
import logging
import os
import threading
import time
from pathlib import Path

import moderngl
import numpy as np
import pytest
from PIL import Image

from engine.clock import SceneClock
from engine.components import Camera, Light, Material, Mesh, Model, Transform
from engine.render.pipeline import Pipeline
from engine.render.target import OffscreenTarget
from engine.renderer import Renderer
from engine.resources.finder import AssetFinder
from engine.resources.hot_reload import HotReloader
from engine.resources.manager import ResourceManager
from engine.systems import scene_systems
from engine.world import World
from tests.conftest import SHADERS
from tools.model_files import GltfBuilder, ObjGroup, box, write_obj

SIZE = (120, 90)


def png(colour: tuple[int, int, int]) -> bytes:
    stream = io.BytesIO()
    Image.new("RGB", (8, 8), colour).save(stream, format="PNG")
    return stream.getvalue()


def cube_builder(colours: bool = False, texture: bytes | None = None) -> GltfBuilder:
    g = GltfBuilder()
    primitive = box()
    if colours:
        primitive.colours = np.tile([0.0, 0.0, 1.0, 1.0], (24, 1))
    if texture is not None:
        primitive.material = g.material(texture=g.image(texture))
    g.scene([g.node("cube", g.mesh([primitive]))])
    return g


def write_obj_cube(path: Path) -> None:
    p = box()
    positions = p.positions
    faces = [[(int(i) + 1, None, None) for i in tri] for tri in p.indices.reshape(-1, 3)]
    write_obj(path, positions, [ObjGroup("cube", None, faces)])


class Stage:
    def __init__(self, ctx: moderngl.Context, root: Path) -> None:
        self.world = World()
        self.resources = ResourceManager(ctx, AssetFinder([root]), [SHADERS])
        self.renderer = Renderer(ctx, self.resources, Pipeline.build(["lit"]))
        self.target = OffscreenTarget(ctx, SIZE)
        for processor, priority in scene_systems(self.world, lambda: self.resources):
            self.world.add_processor(processor, priority)
        self.world.create_entity(Camera(position=(0.0, 1.5, 6.0), pitch=-12.0))
        self.world.create_entity(Light(position=(3.0, 6.0, 8.0), radius=60.0))

    def draw(self, t: float = 0.0) -> np.ndarray:
        self.world.process(SceneClock(time=t))
        self.renderer.draw(self.world, self.target.framebuffer, SIZE, t)
        return self.target.read_pixels().astype(int)

    def close(self) -> None:
        self.target.release()
        self.renderer.release()
        self.resources.close()
        self.world.delete()


@pytest.fixture
def root(tmp_path: Path) -> Path:
    (tmp_path / "models").mkdir()
    return tmp_path


@pytest.fixture
def stage(ctx, root):
    made = Stage(ctx, root)
    yield made
    made.close()


PLACE = dict(position=(0.3, 0.0, 0.0), rotation=(20.0, 35.0, 0.0), scale=(1.2, 1.0, 0.8))


def test_model_cubes_cover_exactly_the_builtin_cubes_pixels(ctx, root):
    cube_builder().write_embedded(root / "models" / "cube.gltf")
    cube_builder().write_glb(root / "models" / "cube.glb")
    write_obj_cube(root / "models" / "cube.obj")
    masks = {}
    for name in ("builtin", "cube.gltf", "cube.glb", "cube.obj"):
        stage = Stage(ctx, root)
        try:
            transform = Transform(**PLACE)
            if name == "builtin":
                material = Material("lit", double_sided=False)
                stage.world.create_entity(transform, Mesh("cube"), material)
            else:
                stage.world.create_entity(transform, Model(f"models/{name}"))
            masks[name] = (stage.draw() != 0).any(axis=2)
        finally:
            stage.close()
    covered = masks["builtin"].sum()
    assert covered > 0.1 * masks["builtin"].size
    for name in ("cube.gltf", "cube.glb", "cube.obj"):
        differ = int((masks[name] != masks["builtin"]).sum())
        assert differ == 0, f"{name}: {differ} of {covered} pixels differ"


def test_embedded_textures_and_vertex_colours_show(stage, root):
    cube_builder(texture=png((255, 0, 0))).write_glb(root / "models" / "red.glb")
    cube_builder(colours=True).write_embedded(root / "models" / "blue.gltf")
    stage.world.create_entity(Transform((-1.5, 0, 0)), Model("models/red.glb"))
    stage.world.create_entity(Transform((1.5, 0, 0)), Model("models/blue.gltf"))
    pixels = stage.draw()
    left, right = pixels[:, : SIZE[0] // 2], pixels[:, SIZE[0] // 2 :]
    red = left[(left != 0).any(axis=2)]
    blue = right[(right != 0).any(axis=2)]
    assert red.size and (red[:, 0] > 3 * np.maximum(red[:, 1], red[:, 2]) + 10).mean() > 0.9
    assert blue.size and (blue[:, 2] > 3 * np.maximum(blue[:, 0], blue[:, 1]) + 10).mean() > 0.9


def test_two_entities_of_one_file_share_gpu_meshes_and_one_batch(stage, root):
    g = GltfBuilder()
    a, b = box(), box((0.5, 2.0, 0.5))
    g.scene([g.node("a", g.mesh([a]), [g.node("b", g.mesh([b]), translation=(0, 2, 0))])])
    g.write_glb(root / "models" / "pair.glb")
    for x in (-2.0, 0.0, 2.0):
        stage.world.create_entity(Transform((x, 0, -4)), Model("models/pair.glb"))
    stage.draw()
    counters = stage.renderer.pipeline.counters
    assert counters.batches == 2 and counters.instances_drawn == 6
    assert stage.resources.stats()["meshes"]["count"] == 2


def test_an_unsupported_extension_is_one_warning_and_the_rest_draws(stage, root, caplog):
    doc = cube_builder(colours=True).embedded()
    doc["extensionsUsed"] = ["KHR_materials_sheen"]
    doc["animations"] = [{"channels": [], "samplers": []}]
    import json

    (root / "models" / "sheen.gltf").write_text(json.dumps(doc))
    for x in (-1.5, 1.5):
        stage.world.create_entity(Transform((x, 0, 0)), Model("models/sheen.gltf"))
    with caplog.at_level(logging.WARNING):
        pixels = stage.draw()
        stage.draw()
    warnings = [r for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 1
    assert "KHR_materials_sheen" in warnings[0].getMessage()
    assert "animations" not in warnings[0].getMessage()  # read and playable now
    assert (pixels != 0).any()


def test_saving_the_model_file_reloads_it_and_a_broken_save_keeps_it(stage, root):
    path = root / "models" / "hot.glb"
    cube_builder(colours=True).write_glb(path)
    stage.world.create_entity(Transform(), Model("models/hot.glb"))
    before = stage.draw()
    clock = [0.0]
    reloader = HotReloader(
        stage.resources, debounce=0.05, interval=0.0, clock=lambda: clock[0], trust_mtime=False
    )

    def settle() -> list:
        """Poll past the quiet period, then until the worker thread's read is swapped in."""
        done = []
        for _ in range(6):
            clock[0] += 0.1
            done += reloader.poll()
        deadline = time.monotonic() + 10.0
        while reloader.pending and time.monotonic() < deadline:
            time.sleep(0.005)
            clock[0] += 0.1
            done += reloader.poll()
        return done

    try:
        settle()  # the model was loaded during a frame: watched from the next poll
        g = GltfBuilder()
        wide = box((2.0, 0.3, 0.3))
        wide.colours = np.tile([0.0, 1.0, 0.0, 1.0], (24, 1))
        g.scene([g.node(mesh=g.mesh([wide]))])
        g.write_glb(path)
        os.utime(path, ns=(time.time_ns() + 10**9, time.time_ns() + 10**9))
        reloads = settle()
        assert [r.ok for r in reloads] == [True]
        after = stage.draw()
        green = after[(after != 0).any(axis=2)]
        assert (green[:, 1] > green[:, 2]).mean() > 0.9 and not np.array_equal(before, after)
        path.write_bytes(path.read_bytes()[:40])  # a half-written save
        os.utime(path, ns=(time.time_ns() + 2 * 10**9, time.time_ns() + 2 * 10**9))
        reloads = settle()
        assert [r.ok for r in reloads] == [False]
        assert "hot.glb: truncated .glb" in next(iter(reloader.errors.values())).message
        assert np.array_equal(stage.draw(), after)  # the last good model keeps drawing
    finally:
        reloader.close()


def test_a_slow_model_read_never_holds_up_a_frame(stage, root, monkeypatch):
    """The file is read on a worker thread (a 200,000-node file froze play for 13 s): every
    poll and frame meanwhile is quick, the old model draws, and the new one swaps in after.
    Closing the reloader mid-read returns at once (its thread is a daemon: exit won't wait)."""
    path = root / "models" / "slow.glb"
    cube_builder().write_glb(path)
    stage.world.create_entity(Transform(), Model("models/slow.glb"))
    before = stage.draw()
    read = stage.resources.read_model
    release = threading.Event()

    def slow_read(name: str):
        release.wait(10.0)  # as long as the test likes: a huge file
        return read(name)

    monkeypatch.setattr(stage.resources, "read_model", slow_read)
    clock = [0.0]
    reloader = HotReloader(
        stage.resources, debounce=0.05, interval=0.0, clock=lambda: clock[0], trust_mtime=False
    )
    try:
        reloader.poll()  # watching the model from here
        cube_builder(colours=True).write_glb(path)
        os.utime(path, ns=(time.time_ns() + 10**9, time.time_ns() + 10**9))
        slowest = 0.0
        for _ in range(20):
            clock[0] += 0.1
            start = time.perf_counter()
            assert reloader.poll() == []
            assert np.array_equal(stage.draw(), before)  # the last good model meanwhile
            slowest = max(slowest, time.perf_counter() - start)
        assert reloader.pending and slowest < 1.0
        release.set()
        deadline = time.monotonic() + 10.0
        reloads = []
        while not reloads and time.monotonic() < deadline:
            time.sleep(0.01)
            reloads = reloader.poll()
        assert [r.ok for r in reloads] == [True] and not reloader.pending
        after = stage.draw()
        blue = after[(after != 0).any(axis=2)]
        assert (blue[:, 2] > blue[:, 1]).mean() > 0.9
        release.clear()
        cube_builder().write_glb(path)
        os.utime(path, ns=(time.time_ns() + 2 * 10**9, time.time_ns() + 2 * 10**9))
        for _ in range(6):
            clock[0] += 0.1
            reloader.poll()
        assert reloader.pending
        start = time.perf_counter()
        reloader.close()
        assert time.perf_counter() - start < 0.5 and not reloader.pending
    finally:
        release.set()
        reloader.close()
