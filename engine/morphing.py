"""Reshape model parts whose morph weights animate: the CPU work, then one buffer write.

A part with :class:`~engine.components.MorphWeights` has its own copy of its mesh (the
model system gives it one); when its weights change, its positions and normals are the
rest shape plus each target times its weight (numpy), written over the copy's vertex
buffer. Parts whose weights never animate share the file's mesh, shaped at load.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import esper

from engine.components import Mesh, MorphWeights
from engine.errors import TarnError
from engine.world import World

if TYPE_CHECKING:
    from engine.resources.manager import ResourceManager


class MorphSystem(esper.Processor):
    """Rewrite the vertices of every part whose morph weights changed since last frame."""

    def __init__(self, world: World, resources: Callable[[], ResourceManager]) -> None:
        self.world = world
        self._resources = resources
        self._shown: dict[int, bytes] = {}  # entity -> the weights its vertices show

    def process(self, *args: Any) -> None:
        resources = self._resources()
        shown: dict[int, bytes] = {}
        for entity, (mesh, morph) in self.world.query(Mesh, MorphWeights):
            if not morph.weights.size:
                continue  # not animated yet: the file's default shape stands
            key = morph.weights.tobytes()
            shown[entity] = key
            if self._shown.get(entity) == key:
                continue
            try:
                primitive = resources.model(mesh.source).primitives[int(mesh.params["primitive"])]
            except (TarnError, KeyError, IndexError):
                continue
            if primitive.morph is None:
                continue
            positions, normals = primitive.morph.shape(morph.weights)
            resources.rewrite_vertices(
                mesh, replace(primitive.mesh, positions=positions, normals=normals)
            )
        self._shown = shown
