"""Joint palettes for skinned model parts, computed in numpy and uploaded every frame.

For a node whose mesh has a skin, each joint's matrix is
``inverse(node's matrix) @ joint's matrix @ inverse bind matrix``, all relative to the
model's root (the owner's transform cancels out), as the glTF specification defines it;
the part's instance matrix then puts the skinned mesh in the world. Node matrices come
from the node entities' transforms, so whatever posed them (the animation system, a
game's own code) shows. The palette is the resource manager's ``skin:<owner>:<node>``
texture, which the skinned vertex stage reads (``shaders/include/skinning.vert.glsl``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import esper
import numpy as np

from engine.components import Model, Transform
from engine.errors import TarnError
from engine.resources.models.data import ModelData
from engine.transform_store import trs_rows
from engine.world import World

if TYPE_CHECKING:
    from engine.model_system import ModelSystem
    from engine.resources.manager import ResourceManager

SKIN_PROGRAM = "skinned@lit"


def palette_key(owner: int, node: int) -> str:
    return f"skin:{owner}:{node}"


def node_matrices(data: ModelData, local: np.ndarray) -> np.ndarray:
    """(nodes, 4, 4) matrices relative to the model's root from (nodes, 4, 4) local ones."""
    out = np.array(local, dtype=np.float64)
    stack = [(root, np.eye(4)) for root in data.roots]
    while stack:
        index, parent = stack.pop()
        out[index] = parent @ local[index]
        stack.extend((child, out[index]) for child in data.nodes[index].children)
    return out


def joint_matrices(data: ModelData, node: int, world: np.ndarray) -> np.ndarray:
    """(joints, 4, 4) skinning matrices of ``node``'s skin from root-relative node matrices."""
    skin_index = data.nodes[node].skin
    assert skin_index is not None
    skin = data.skins[skin_index]
    joints = world[np.asarray(skin.joints)]
    return np.linalg.inv(world[node]) @ joints @ skin.inverse_binds


class SkinSystem(esper.Processor):
    """Write every skinned part's joint palette from its model's node entities."""

    def __init__(
        self, world: World, resources: Callable[[], ResourceManager], models: ModelSystem
    ) -> None:
        self.world = world
        self._resources = resources
        self._models = models
        self._written: dict[str, int] = {}  # palette key -> owner

    def process(self, *args: Any) -> None:
        resources = self._resources()
        live: set[str] = set()
        for owner, model in self.world.component_list(Model):
            nodes = self._models.node_entities(owner)
            if not nodes:
                continue
            try:
                data = resources.model(model.source)
            except TarnError:
                continue
            skinned = [i for i, n in enumerate(data.nodes) if n.skin is not None and n.primitives]
            if not skinned or len(nodes) != len(data.nodes):
                continue
            world = node_matrices(data, self._locals(data, nodes))
            for node in skinned:
                key = palette_key(owner, node)
                rows = joint_matrices(data, node, world)[:, :3, :]
                resources.joint_palette(key, rows)
                self._written[key] = owner
                live.add(key)
        for key in [k for k in self._written if k not in live]:
            del self._written[key]
            resources.release_palette(key)

    def _locals(self, data: ModelData, nodes: dict[int, int]) -> np.ndarray:
        """Each node entity's own matrix, built in one numpy call."""
        count = len(data.nodes)
        trs = np.zeros((count, 9))
        trs[:, 6:] = 1.0
        for index, entity in nodes.items():
            if esper.entity_exists(entity):
                transform = self.world.component(entity, Transform)
                trs[index] = (*transform.position, *transform.rotation, *transform.scale)
        local = np.tile(np.eye(4), (count, 1, 1))
        local[:, :3, :] = trs_rows(trs[:, :3], trs[:, 3:6], trs[:, 6:])
        return local
