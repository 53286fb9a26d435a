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

SKIN_VERTEX = "skinned"  # shaders/skinned.vert: skinned parts draw skinned@lit...


def palette_key(owner: int, node: int) -> str:
    return f"skin:{owner}:{node}"


def node_matrices(data: ModelData, local: np.ndarray) -> np.ndarray:
    """(..., nodes, 4, 4) matrices relative to the model's root from local ones.

    Any leading axes (one per character) are composed together: a loop over the nodes,
    parents first, each step a batched matrix product.
    """
    out = np.array(local, dtype=np.float64)
    order: list[tuple[int, int]] = []  # (node, parent or -1), parents first
    stack = [(root, -1) for root in data.roots]
    while stack:
        index, parent = stack.pop()
        order.append((index, parent))
        stack.extend((child, index) for child in data.nodes[index].children)
    for index, parent in order:
        if parent >= 0:
            out[..., index, :, :] = out[..., parent, :, :] @ local[..., index, :, :]
    return out


def joint_matrices(data: ModelData, node: int, world: np.ndarray) -> np.ndarray:
    """(..., joints, 4, 4) skinning matrices of ``node``'s skin from root-relative ones."""
    skin_index = data.nodes[node].skin
    assert skin_index is not None
    skin = data.skins[skin_index]
    joints = world[..., np.asarray(skin.joints), :, :]
    inverse = np.linalg.inv(world[..., node, :, :])[..., None, :, :]
    return inverse @ joints @ skin.inverse_binds


class SkinSystem(esper.Processor):
    """Write every skinned part's joint palette from its model's node entities.

    Characters of one model are computed together: their node matrices in one batch,
    then one palette upload each.
    """

    def __init__(
        self, world: World, resources: Callable[[], ResourceManager], models: ModelSystem
    ) -> None:
        self.world = world
        self._resources = resources
        self._models = models
        self._written: dict[str, int] = {}  # palette key -> owner
        self._transforms: dict[int, tuple[dict[int, int], list[Transform | None]]] = {}

    def process(self, *args: Any) -> None:
        resources = self._resources()
        by_model: dict[str, tuple[ModelData, list[int]]] = {}
        for owner, model in self.world.component_list(Model):
            nodes = self._models.node_entities(owner)
            if not nodes:
                continue
            try:
                data = resources.model(model.source)
            except TarnError:
                continue
            if data.skins and len(nodes) == len(data.nodes):
                by_model.setdefault(model.source, (data, []))[1].append(owner)
        live: set[str] = set()
        for data, owners in by_model.values():
            skinned = [i for i, n in enumerate(data.nodes) if n.skin is not None and n.primitives]
            world = node_matrices(data, self._locals(data, owners))
            for node in skinned:
                rows = joint_matrices(data, node, world)[..., :3, :]
                for owner, palette in zip(owners, rows, strict=True):
                    key = palette_key(owner, node)
                    resources.joint_palette(key, palette)
                    self._written[key] = owner
                    live.add(key)
        for key in [k for k in self._written if k not in live]:
            del self._written[key]
            resources.release_palette(key)
        for owner in [o for o in self._transforms if not self._models.node_entities(o)]:
            del self._transforms[owner]

    def _locals(self, data: ModelData, owners: list[int]) -> np.ndarray:
        """(owners, nodes, 4, 4): each node entity's own matrix, built in one numpy call."""
        count = len(data.nodes)
        trs = np.zeros((len(owners), count, 9), dtype=np.float32)
        trs[..., 6:] = 1.0
        for c, owner in enumerate(owners):
            for index, transform in enumerate(self._node_transforms(owner, count)):
                if transform is not None:
                    row = trs[c, index]
                    row[:3], row[3:6], row[6:] = (
                        transform.position,
                        transform.rotation,
                        transform.scale,
                    )
        flat = trs.reshape(-1, 9)
        local = np.tile(np.eye(4), (flat.shape[0], 1, 1))
        local[:, :3, :] = trs_rows(flat[:, :3], flat[:, 3:6], flat[:, 6:])
        return local.reshape(len(owners), count, 4, 4)

    def _node_transforms(self, owner: int, count: int) -> list[Transform | None]:
        nodes = self._models.node_entities(owner)
        cached = self._transforms.get(owner)
        if cached is not None and cached[0] is nodes:
            return cached[1]
        transforms: list[Transform | None] = [None] * count
        for index, entity in nodes.items():
            if esper.entity_exists(entity):
                transforms[index] = self.world.component(entity, Transform)
        self._transforms[owner] = (nodes, transforms)
        return transforms
