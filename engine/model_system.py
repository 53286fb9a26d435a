"""Turn Model components into entities: one per node of the file's tree, drawn by lit.

For an entity with a :class:`~engine.components.Model`, the system makes a pivot
(:class:`~engine.components.ModelRoot`) under it, then an entity per node of the file
(transform, and the node's mesh primitive with a material built from the file), each a
:class:`~engine.components.ModelPart` hanging from its parent node; a node with several
primitives gets a child entity per primitive. The hierarchy system links them in the
transform store, so the tree composes under the entity's own transform. Meshes are
``Mesh("model", source, {"primitive": i})``: the resource manager builds them once per
file, so every entity naming that file shares them and the lit pass draws each part of
all of them as one instanced batch.

Parts are rebuilt when a Model field is assigned or its file is reloaded, and go with
their owner. :class:`SwaySystem` rocks the pivots of entities with a
:class:`~engine.components.Sway`, as a pure function of scene time.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from typing import TYPE_CHECKING, Any

import esper
import numpy as np

from engine.clock import SceneClock
from engine.components import (
    Camera,
    Material,
    Mesh,
    Model,
    ModelPart,
    ModelRoot,
    MorphWeights,
    PbrSurface,
    Sway,
    Transform,
)
from engine.errors import TarnError
from engine.resources.models import ModelData, ModelMaterial
from engine.resources.models.data import ModelCamera
from engine.skinning import SKIN_VERTEX, palette_key
from engine.world import World

if TYPE_CHECKING:
    from engine.resources.manager import ResourceManager

DEFAULT_PROGRAM = "lit"
PBR_PROGRAM = "pbr"
MORPH_PARTS = 1 << 20  # a part's own mesh key: owner * MORPH_PARTS + node
RETRY_SECONDS = 1.0  # a model that failed to load is tried again at most this often


@dataclass
class _Spawned:
    model: Model
    key: tuple[Any, ...]
    generation: int
    parts: list[int] = field(default_factory=list)
    nodes: dict[int, int] = field(default_factory=dict)  # node index -> its entity
    morphs: dict[int, MorphWeights] = field(default_factory=dict)  # animated weights


def model_material(material: ModelMaterial, model: Model, mirrored: bool = False) -> Material:
    """The lit material for one of a file's materials, with the entity's overrides on top.

    A part under a mirroring transform (a negative scale in the file) keeps its culling
    with the winding turned round (``mirrored``), as glTF asks: drawing it double-sided
    would show the faces the file meant hidden.
    """
    matrix = material.texture_matrix
    return Material(
        program=model.program or lit_program(material.features),
        texture_matrix=np.eye(4, dtype=np.float32) if matrix is None else matrix.copy(),
        textures={**material.textures, **model.textures},
        uniforms={**material.uniforms, **model.uniforms},
        blend=material.blend,
        depth_write=not material.blend,
        colour=material.colour,  # Material makes each a float
        double_sided=material.double_sided,
        alpha_cutoff=material.alpha_cutoff,
        mirrored=mirrored,
        samplers=dict(material.samplers),
        cast_shadows=model.cast_shadows,
        receive_shadows=model.receive_shadows,
    )


def lit_program(features: set[str] | frozenset[str], skinned: bool = False) -> str:
    """The lit variant with just the optional code a model material uses (``lit#A,B``),
    drawn with the skinned vertex stage (``skinned@lit...``) for a skinned part."""
    name = DEFAULT_PROGRAM + ("#" + ",".join(sorted(features)) if features else "")
    return SKIN_VERTEX + "@" + name if skinned else name


def pbr_program(features: set[str] | frozenset[str], skinned: bool = False) -> str:
    """The pbr variant for a metallic-roughness material (``pbr#A,B``, ``skinned@pbr...``)."""
    name = PBR_PROGRAM + ("#" + ",".join(sorted(features)) if features else "")
    return SKIN_VERTEX + "@" + name if skinned else name


def draws_pbr(model: Model, material: ModelMaterial, unlit: bool) -> bool:
    """Whether a part goes to the pbr pass: a pbr model's glTF metallic-roughness material
    (an OBJ's, or an unlit one, KHR_materials_unlit, stays with lit)."""
    if model.shading != "pbr" or unlit or "MODEL_UNLIT" in material.features:
        return False
    return material.metallic_roughness


def pbr_material(made: Material, source: ModelMaterial, model: Model, palette: str) -> None:
    """Turn a part's lit material into the pbr pass's: its data maps, factors, variant."""
    made.textures = {**made.textures, **source.pbr_textures, **model.textures}
    made.uniforms = {**source.pbr_uniforms, **made.uniforms}
    if not model.program:
        features = (source.features | source.pbr_features) - {"MODEL_EMISSIVE"}
        made.program = pbr_program(features, skinned=bool(palette))


def model_mesh(source: str, primitive: int) -> Mesh:
    return Mesh("model", source, {"primitive": float(primitive)})


class ModelSystem(esper.Processor):
    """Keep every Model's parts in the world; ``resources`` gives the open manager."""

    def __init__(self, world: World, resources: Callable[[], ResourceManager]) -> None:
        self.world = world
        self._resources = resources
        self._spawned: dict[int, _Spawned] = {}
        self._changes: dict[int, Any] = {}
        self._seen: object = None
        self._revision = -1
        self._failed: dict[int, tuple[tuple[Any, ...], str]] = {}
        self._retry_at = 0.0

    def parts(self, owner: int) -> list[int]:
        """The entities made for ``owner``'s model, pivot first (empty if none)."""
        spawned = self._spawned.get(owner)
        return list(spawned.parts) if spawned is not None else []

    def node_entities(self, owner: int) -> dict[int, int]:
        """Node index -> the entity made for it, for ``owner``'s model (empty if none)."""
        spawned = self._spawned.get(owner)
        return spawned.nodes if spawned is not None else {}

    def morph_weights(self, owner: int) -> dict[int, MorphWeights]:
        """Node index -> the weights its parts are reshaped by, for nodes whose file
        animates them (empty if none)."""
        spawned = self._spawned.get(owner)
        return spawned.morphs if spawned is not None else {}

    def process(self, *args: Any) -> None:
        world = self.world
        models = world.component_list(Model)
        resources = self._resources()
        retry = bool(self._failed) and time.monotonic() >= self._retry_at
        if (
            models is self._seen
            and not self._changes
            and resources.model_revision == self._revision
            and not retry
        ):
            self._raise()
            return
        self._seen = models
        self._revision = resources.model_revision
        self._changes.clear()
        current = {entity: model for entity, model in models}
        for owner in [o for o, s in self._spawned.items() if current.get(o) is not s.model]:
            self._despawn(owner)
        for owner in [o for o in self._failed if o not in current]:
            del self._failed[owner]
        for entity, model in current.items():
            key = _signature(model)
            spawned = self._spawned.get(entity)
            generation = _generation(resources, model.source)
            if spawned is not None and spawned.key == key and spawned.generation == generation:
                continue
            failed = self._failed.get(entity)
            if failed is not None and failed[0] == key and not retry:
                continue
            if spawned is not None:
                self._despawn(entity)
            try:
                data = resources.model(model.source)
                self._spawn(entity, model, key, data, _generation(resources, model.source))
                self._failed.pop(entity, None)
            except TarnError as exc:
                self._failed[entity] = (key, str(exc))
        if self._failed:
            self._retry_at = time.monotonic() + RETRY_SECONDS
        self._seen = world.component_list(Model)  # what spawning made is no news
        self._raise()

    def _raise(self) -> None:
        if self._failed:
            messages = dict.fromkeys(message for _, message in self._failed.values())
            raise TarnError("\n".join(messages))

    # ---- parts -----------------------------------------------------------------------

    def _spawn(
        self, owner: int, model: Model, key: tuple[Any, ...], data: ModelData, generation: int
    ) -> None:
        world = self.world
        root = world.create_entity(Transform(), ModelRoot(owner))
        parts = [root]
        materials: dict[tuple[int | None, bool, bool, str], Material] = {}

        def material_for(primitive: int, mirrored: bool, palette: str = "") -> Material:
            part = data.primitives[primitive]
            palette = palette if part.mesh.joints is not None else ""
            key = (part.material, mirrored, part.unlit, palette)
            made = materials.get(key)
            if made is None:
                index = part.material
                source = data.materials[index] if index is not None else ModelMaterial()
                made = materials[key] = model_material(source, model, mirrored)
                features = source.features | ({"MODEL_UNLIT"} if part.unlit else set())
                if palette:  # deformed by its joints (engine.skinning)
                    made.textures["u_joints"] = palette
                if not model.program:
                    made.program = lit_program(features, skinned=bool(palette))
                if draws_pbr(model, source, part.unlit):
                    pbr_material(made, source, model, palette)
            return made

        def marker_for(primitive: int) -> list[Any]:
            part = data.primitives[primitive]
            index = part.material
            source = data.materials[index] if index is not None else ModelMaterial()
            if not draws_pbr(model, source, part.unlit):
                return []
            return [PbrSurface(environment=model.environment)]

        nodes: dict[int, int] = {}
        morphs: dict[int, MorphWeights] = {}
        animated = {c.node for a in data.animations for c in a.channels if c.path == "weights"}

        def mesh_for(node: int, primitive: int) -> Mesh:
            mesh = model_mesh(model.source, primitive)
            if node in animated and data.primitives[primitive].morph is not None:
                # Its own copy of the geometry, reshaped as its weights animate.
                mesh.params["part"] = float(owner * MORPH_PARTS + node)
            return mesh

        stack = [(index, root, False) for index in reversed(data.roots)]
        while stack:
            index, parent, mirrored = stack.pop()
            node = data.nodes[index]
            mirrored = mirrored != _flips(node.scale)
            components: list[Any] = [
                Transform(np.array(node.position), np.array(node.rotation), np.array(node.scale)),
                ModelPart(owner, parent, index),
            ]
            primitives = node.primitives
            palette = palette_key(owner, index) if node.skin is not None else ""
            alone = len(primitives) == 1 and node.instances is None
            if index in animated and any(data.primitives[p].morph for p in primitives):
                morphs[index] = MorphWeights()
            if alone:
                components += [
                    mesh_for(index, primitives[0]),
                    material_for(primitives[0], mirrored, palette),
                    *marker_for(primitives[0]),
                ]
                if index in morphs:
                    components.append(morphs[index])
            if node.camera is not None:
                components.append(node_camera(data.cameras[node.camera]))
            entity = nodes[index] = world.create_entity(*components)
            parts.append(entity)
            if not alone:
                # Several primitives, or instances: an entity each, hanging from the node.
                for place, flipped in _placements(node.instances, mirrored):
                    for p in primitives:
                        made = [
                            place(),
                            ModelPart(owner, entity, index),
                            mesh_for(index, p),
                            material_for(p, flipped, palette),
                            *marker_for(p),
                        ]
                        if index in morphs:
                            made.append(morphs[index])
                        parts.append(world.create_entity(*made))
            stack.extend((child, entity, mirrored) for child in reversed(node.children))
        self._spawned[owner] = _Spawned(model, key, generation, parts, nodes, morphs)
        watchers = model.__dict__.setdefault("_watchers", [])
        if self._changes not in watchers:
            watchers.append(self._changes)

    def _despawn(self, owner: int) -> None:
        spawned = self._spawned.pop(owner)
        for entity in spawned.parts:
            if esper.entity_exists(entity):
                self.world.delete_entity(entity)
        watchers = spawned.model.__dict__.get("_watchers", [])
        if self._changes in watchers and not any(
            s.model is spawned.model for s in self._spawned.values()
        ):
            watchers.remove(self._changes)


def node_camera(camera: ModelCamera) -> Camera:
    """A file's camera as an engine camera: inactive until chosen, moved by no controller
    (engine.model_cameras keeps it at its node)."""
    return Camera(fov=camera.fov, near=camera.near, far=camera.far, active=False, controller="none")


def _flips(scale: Any) -> bool:
    """Whether a scale mirrors (an odd number of negative factors)."""
    return sum(1 for s in scale if s < 0) % 2 == 1


def _placements(
    instances: np.ndarray | None, mirrored: bool
) -> list[tuple[Callable[[], Transform], bool]]:
    """Where a node's primitives go: at the node, or at each of its instances.

    Each is a Transform factory (a new Transform per entity) and whether it mirrors.
    """
    if instances is None:
        return [(Transform, mirrored)]
    return [(partial(_instance_transform, row), mirrored != _flips(row[6:])) for row in instances]


def _instance_transform(row: np.ndarray) -> Transform:
    return Transform(row[:3].copy(), row[3:6].copy(), row[6:].copy())


def _signature(model: Model) -> tuple[Any, ...]:
    """What the parts are built from: a change to any of it rebuilds them."""
    uniforms = tuple(
        (k, tuple(v) if isinstance(v, list | tuple) else v)
        for k, v in sorted(model.uniforms.items())
    )
    textures = tuple(sorted(model.textures.items()))
    shadows = (model.cast_shadows, model.receive_shadows)
    shading = (model.shading, model.environment)
    return (model.source, model.program, textures, uniforms, shadows, shading)


def _generation(resources: ResourceManager, source: str) -> int:
    try:
        return resources.model_generation(source)
    except TarnError:  # not loaded yet
        return 0


class SwaySystem(esper.Processor):
    """Rock each swaying model's pivot: angles and heave are sines of the scene time.

    A pure function of time, not an accumulator, so a still at ``--time T`` shows what
    play shows at T.
    """

    def __init__(self, world: World) -> None:
        self.world = world

    def process(self, clock: SceneClock) -> None:
        world = self.world
        for _, (root, transform) in world.query(ModelRoot, Transform):
            alive = esper.entity_exists(root.owner)
            sway = world.try_component(root.owner, Sway) if alive else None
            if sway is None:
                if transform.rotation.any() or transform.position.any():
                    transform.rotation = (0.0, 0.0, 0.0)
                    transform.position = (0.0, 0.0, 0.0)
                continue
            rotation, position = sway_pose(sway, clock.time)
            transform.rotation = rotation
            transform.position = position


def sway_pose(
    sway: Sway, time_s: float
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """The pivot's rotation (degrees) and position at scene time ``time_s``."""
    period = max(float(sway.period), 1e-3)
    angle = 2.0 * math.pi * (time_s + sway.phase) / period
    rotation = (
        sway.pitch * math.sin(angle),
        0.0,
        sway.roll * math.sin(angle + math.pi / 2.0),
    )
    return rotation, (0.0, sway.heave * math.sin(2.0 * angle), 0.0)
