"""Render a model of the shared Khronos corpus headless, framed by its bounds.

Tests read the corpus where it lies (``../shared/corpus``), never copied into the project.
"""

from __future__ import annotations

from pathlib import Path

import moderngl
import numpy as np

from engine.clock import SceneClock
from engine.components import Camera, Light, Model, Transform
from engine.render.pipeline import Pipeline
from engine.render.target import OffscreenTarget
from engine.renderer import Renderer
from engine.resources.finder import AssetFinder
from engine.resources.manager import ResourceManager
from engine.resources.models import ModelData
from engine.systems import scene_systems
from engine.world import World
from tests.conftest import REPO, SHADERS

CORPUS = REPO.parent.parent / "shared" / "corpus"
if not CORPUS.is_dir():
    CORPUS = Path("/work/shared/corpus")
KHRONOS = CORPUS / "khronos"


def node_bounds(data: ModelData) -> tuple[np.ndarray, np.ndarray]:
    """The model's world box (low, high) from its node tree, its own transforms applied."""
    low, high = np.full(3, np.inf), np.full(3, -np.inf)
    stack = [(index, np.eye(4)) for index in data.roots]
    while stack:
        index, parent = stack.pop()
        node = data.nodes[index]
        matrix = parent @ Transform(node.position, node.rotation, node.scale).matrix()
        for p in node.primitives:
            points = data.primitives[p].mesh.positions
            if points.size:
                world = points @ matrix[:3, :3].T + matrix[:3, 3]
                low, high = np.minimum(low, world.min(0)), np.maximum(high, world.max(0))
        for row in [] if node.instances is None else node.instances:
            extra = Transform(row[:3], row[3:6], row[6:]).matrix()
            for p in node.primitives:
                points = data.primitives[p].mesh.positions
                if points.size:
                    m = matrix @ extra
                    world = points @ m[:3, :3].T + m[:3, 3]
                    low, high = np.minimum(low, world.min(0)), np.maximum(high, world.max(0))
        stack.extend((child, matrix) for child in node.children)
    return low, high


class CorpusStage:
    """One model of the corpus in a fresh world, lit from the camera's side (or unlit).

    The camera looks at the model's centre from ``yaw`` and ``pitch`` (degrees), far
    enough back to see all of it; ``overrides`` go to the Model component.
    """

    def __init__(
        self,
        ctx: moderngl.Context,
        model: str,
        size: tuple[int, int] = (256, 256),
        yaw: float = 0.0,
        pitch: float = 0.0,
        light: bool = True,
        passes: tuple[str, ...] = ("lit",),
        **overrides: object,
    ) -> None:
        self.size = size
        self.world = World()
        self.resources = ResourceManager(ctx, AssetFinder([CORPUS, REPO / "assets"]), [SHADERS])
        self.renderer = Renderer(ctx, self.resources, Pipeline.build(list(passes)))
        self.target = OffscreenTarget(ctx, size)
        for processor, priority in scene_systems(self.world, lambda: self.resources):
            self.world.add_processor(processor, priority)
        self.model = self.world.create_entity(Transform(), Model(model, **overrides))  # type: ignore[arg-type]
        data = self.resources.model(model)
        low, high = node_bounds(data)
        centre = (low + high) / 2.0
        radius = float(np.linalg.norm(high - low)) / 2.0 or 1.0
        y, p = np.radians(yaw), np.radians(pitch)
        forward = np.array([-np.sin(y) * np.cos(p), np.sin(p), -np.cos(y) * np.cos(p)])
        eye = centre - forward * radius * 2.6
        self.camera = Camera(
            position=eye, yaw=yaw, pitch=pitch, near=radius * 0.05, far=radius * 20.0, fov=45.0
        )
        self.world.create_entity(self.camera)
        if light:
            self.world.create_entity(Light(position=tuple(eye + radius), radius=radius * 40.0))

    def draw(self, t: float = 0.0) -> np.ndarray:
        self.world.process(SceneClock(time=t))
        self.renderer.draw(self.world, self.target.framebuffer, self.size, t)
        return self.target.read_pixels()

    def close(self) -> None:
        self.target.release()
        self.renderer.release()
        self.resources.close()
        self.world.delete()
