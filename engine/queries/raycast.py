"""Raycasts against a world: the terrain, every mesh and model part, and water by mask.

``raycast(world, origin, direction)`` answers one ray, :func:`raycast_many` arrays of
them; both are plain functions of the world, so systems, tools and tests call them the
same way. Per call, in numpy:

1. the world's transform store is synced (a no-op when nothing moved);
2. each kind of target (terrain, water, meshes: every entity with a transform, mesh and
   material, as the passes draw them) keeps its instances' world boxes in a
   :class:`~engine.queries.boxtree.BoxTree`, regathered when entities come or go,
   refitted when transforms moved: a ray meets only the instances whose boxes it crosses;
3. each candidate ray is carried into the instance's own space (the inverse of its world
   matrix, parents included) and tested exactly against the mesh's triangles, which are
   built once per mesh and shared (:mod:`engine.queries.geometry`).

Distances are along the normalised direction, in world units. Caches live on the world
(``world.__dict__``), never in this module, so worlds and tests never share them.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Collection
from dataclasses import dataclass

import numpy as np

from engine.components import Material, Mesh, ModelPart, Name, Terrain, Transform, Water
from engine.errors import TarnError
from engine.queries.boxtree import BoxTree, Rays, all_pairs
from engine.queries.geometry import (
    Geometry,
    GeometryCache,
    GeometrySource,
    LocalHits,
    mesh_key,
    nearest_in_waves,
)
from engine.transform_store import TransformStore
from engine.world import World

BRUTE_FORCE_INSTANCES = 32  # fewer instances than this are tested without a tree
_SCENE_KEY = "_ray_scene"


class RayMask(enum.IntFlag):
    """What a ray may hit. Water is left out of :attr:`SOLID`, the default."""

    TERRAIN = 1
    MESHES = 2
    WATER = 4
    SOLID = TERRAIN | MESHES
    ALL = TERRAIN | MESHES | WATER


KIND_NAMES = {RayMask.TERRAIN: "terrain", RayMask.MESHES: "mesh", RayMask.WATER: "water"}


@dataclass(frozen=True)
class Hit:
    """The first thing a ray met.

    ``normal`` is the unit face normal of the triangle hit, on its outward
    (counter-clockwise) side, in world space; ``front`` is False when the ray met the
    triangle from behind (from inside a closed mesh). ``triangle`` numbers the triangle in
    its mesh (for a heightmap, ``2 * (row * (columns - 1) + column) + k``); ``node`` is the
    model file's node for a model part, else None.
    """

    entity: int
    point: np.ndarray
    normal: np.ndarray
    distance: float
    kind: str  # "terrain", "mesh" or "water"
    front: bool
    triangle: int
    node: int | None = None


@dataclass
class RayHits:
    """The first hit of each ray of a batch, as arrays; ``entity`` -1 where a ray hit nothing.

    Misses have ``distance`` inf, and zeros for point and normal.
    """

    entity: np.ndarray  # (n,) int64
    point: np.ndarray  # (n, 3) float64
    normal: np.ndarray  # (n, 3) float64, unit length
    distance: np.ndarray  # (n,) float64
    kind: np.ndarray  # (n,) int: a RayMask bit, 0 for a miss
    front: np.ndarray  # (n,) bool
    triangle: np.ndarray  # (n,) int64

    def __len__(self) -> int:
        return int(self.entity.shape[0])

    @property
    def hit(self) -> np.ndarray:
        return self.entity >= 0

    def at(self, index: int, world: World | None = None) -> Hit | None:
        """Ray ``index``'s hit as a :class:`Hit` (with the model node when ``world`` is given)."""
        entity = int(self.entity[index])
        if entity < 0:
            return None
        node = None
        if world is not None:
            part = world.try_component(entity, ModelPart)
            node = None if part is None else part.node
        return Hit(
            entity=entity,
            point=self.point[index].copy(),
            normal=self.normal[index].copy(),
            distance=float(self.distance[index]),
            kind=KIND_NAMES[RayMask(int(self.kind[index]))],
            front=bool(self.front[index]),
            triangle=int(self.triangle[index]),
            node=node,
        )


def raycast(
    world: World,
    origin: np.ndarray | tuple[float, float, float],
    direction: np.ndarray | tuple[float, float, float],
    max_distance: float = math.inf,
    mask: RayMask = RayMask.SOLID,
    *,
    geometry: GeometrySource | None = None,
    exclude: Collection[int] = (),
    back_faces: bool = True,
) -> Hit | None:
    """The first thing along one ray within ``max_distance``, or None.

    ``geometry`` reads heightmap and model meshes (the ``ResourceManager``); once given it
    is remembered for the world. ``exclude`` lists entities to see through (a player's
    own body; a model's parts with it); ``back_faces`` False lets a ray leave a closed
    mesh it starts inside.
    """
    hits = raycast_many(
        world,
        np.asarray(origin, dtype=np.float64).reshape(1, 3),
        np.asarray(direction, dtype=np.float64).reshape(1, 3),
        max_distance,
        mask,
        geometry=geometry,
        exclude=exclude,
        back_faces=back_faces,
    )
    return hits.at(0, world)


def raycast_many(
    world: World,
    origins: np.ndarray,
    directions: np.ndarray,
    max_distance: float | np.ndarray = math.inf,
    mask: RayMask = RayMask.SOLID,
    *,
    geometry: GeometrySource | None = None,
    exclude: Collection[int] = (),
    back_faces: bool = True,
) -> RayHits:
    """The first hit of each of n rays: ``origins`` and ``directions`` are (n, 3).

    The same answers as n calls of :func:`raycast`, in one pass of numpy per level of the
    trees; ``max_distance`` is one number or one per ray.
    """
    origins = np.asarray(origins, dtype=np.float64).reshape(-1, 3)
    directions = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
    if origins.shape != directions.shape:
        raise TarnError(
            f"raycast: {len(origins)} origins but {len(directions)} directions; give one each"
        )
    length = np.linalg.norm(directions, axis=1)
    if not np.all(length > 0.0) or not np.all(np.isfinite(origins)):
        raise TarnError("raycast: every direction must be non-zero and every origin finite")
    directions = directions / length[:, None]
    limit = np.broadcast_to(np.asarray(max_distance, dtype=np.float64), length.shape).copy()
    scene = ray_scene(world)
    if geometry is not None:
        scene.source = geometry
    skip = with_model_parts(world, exclude)
    return scene.cast(origins, directions, limit, RayMask(mask), skip, back_faces)


def with_model_parts(world: World, entities: Collection[int]) -> set[int]:
    """``entities`` and the parts of any models among them: a model is drawn by its parts
    (entities of their own), so seeing through a model means seeing through those."""
    chosen = set(entities)
    if chosen:
        chosen.update(e for e, part in world.component_list(ModelPart) if part.owner in chosen)
    return chosen


def ray_scene(world: World) -> RayScene:
    """The world's raycast caches (made on first use, kept on the world itself)."""
    scene = world.__dict__.get(_SCENE_KEY)
    if scene is None:
        scene = world.__dict__[_SCENE_KEY] = RayScene(world)
    return scene


def entity_label(world: World, entity: int) -> str:
    """An entity's name for people: its own, or its model owner's and the node."""
    name = world.try_component(entity, Name)
    if name is not None:
        return name.value
    part = world.try_component(entity, ModelPart)
    if part is not None:
        owner = world.try_component(part.owner, Name)
        label = owner.value if owner is not None else f"entity {part.owner}"
        return f"{label} (model node {part.node})"
    return f"entity {entity}"


@dataclass
class _Instances:
    """One kind of target's instances: store rows, geometries and world boxes."""

    entity: np.ndarray
    rows: np.ndarray
    geometry: np.ndarray  # index into RayScene.geometries (and meshes)
    lows: np.ndarray  # world boxes as columns, (3, n)
    highs: np.ndarray
    tree: BoxTree | None

    def candidates(
        self, origins: np.ndarray, directions: np.ndarray, t_max: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(ray, instance, entry) for the world boxes the rays cross within ``t_max``."""
        rays = Rays.of(origins, directions, t_max)
        if self.tree is not None:
            return self.tree.candidates(rays)
        return all_pairs(rays, self.lows, self.highs)


class _Changes(dict[int, object]):
    """The meshes assigned to since the last look, equal only to itself: a mesh's watcher
    list holds the passes' change sets too, and ``in`` / ``remove`` must find this one."""

    def __eq__(self, other: object) -> bool:
        return self is other


@dataclass
class _Members:
    """One kind of target's entities as arrays, remade only on a structural change."""

    entity: np.ndarray
    rows: np.ndarray  # transform store rows
    mesh: np.ndarray  # index into RayScene.meshes (and geometries)


class RayScene:
    """A world's targets for rays, rebuilt from the world only where something changed.

    A structural change (an entity or component added or removed, a mesh assigned to)
    regathers the entities; a moved transform only recomputes the world boxes and refits
    the trees in their old order (no sort); a replaced model file rebuilds its geometry.
    """

    def __init__(self, world: World) -> None:
        self.world = world
        self.source: GeometrySource | None = None
        self.cache = GeometryCache()
        self.meshes: list[Mesh] = []  # one per distinct mesh key
        self.geometries: list[Geometry | None] = []  # the same order
        self._seen: tuple[object, ...] = ()
        self._tick = -1
        self._changes = _Changes()
        self._watched: dict[int, Mesh] = {}
        self._members: dict[RayMask, _Members] = {}
        self._groups: dict[RayMask, _Instances] = {}

    def cast(
        self,
        origins: np.ndarray,
        directions: np.ndarray,
        limit: np.ndarray,
        mask: RayMask,
        exclude: Collection[int],
        back_faces: bool,
    ) -> RayHits:
        self._refresh()
        count = len(origins)
        best = LocalHits.none(count)
        best.t[:] = limit
        entity = np.full(count, -1, dtype=np.int64)
        kind = np.zeros(count, dtype=np.int64)
        skip = np.fromiter(exclude, dtype=np.int64) if exclude else None
        for bit in (RayMask.TERRAIN, RayMask.WATER, RayMask.MESHES):  # big, few ones first
            group = self._groups.get(bit)
            if not mask & bit or group is None:
                continue
            won = self._cast_group(group, origins, directions, best, entity, skip, back_faces)
            kind[won] = int(bit)
        return self._result(origins, directions, best, entity, kind)

    # ---- keeping up with the world -----------------------------------------------------

    def _refresh(self) -> None:
        world = self.world
        store = world.transforms
        store.follow(world.component_list(Transform))
        store.sync()
        seen = (
            world.query(Transform, Mesh, Material),
            world.component_list(Terrain),
            world.component_list(Water),
        )
        structural = len(seen) != len(self._seen) or any(
            a is not b for a, b in zip(seen, self._seen, strict=True)
        )
        if structural or self._changes:
            self._seen = seen
            self._changes.clear()
            self._collect(seen)
            self._place(store, refit=False)
        elif store.tick != self._tick or self._sources_changed():
            self._place(store, refit=True)

    def _collect(self, seen: tuple[list, list, list]) -> None:
        """Sort the mesh entities into terrain, water and meshes; watch their meshes."""
        terrains = {entity for entity, _ in seen[1]}
        waters = {entity for entity, _ in seen[2]}
        store = self.world.transforms
        index: dict[str, int] = {}
        meshes: list[Mesh] = []
        lists: dict[RayMask, tuple[list[int], list[int], list[int]]] = {
            bit: ([], [], []) for bit in (RayMask.TERRAIN, RayMask.WATER, RayMask.MESHES)
        }
        current: dict[int, Mesh] = {}
        for entity, (transform, mesh, _material) in seen[0]:
            bit = RayMask.MESHES
            if entity in terrains:
                bit = RayMask.TERRAIN
            elif entity in waters:
                bit = RayMask.WATER
            key = mesh_key(mesh)
            k = index.get(key)
            if k is None:
                k = index[key] = len(meshes)
                meshes.append(mesh)
            entities, rows, kinds = lists[bit]
            entities.append(entity)
            rows.append(store.adopt(transform))
            kinds.append(k)
            current[id(mesh)] = mesh
        self._watch(current)
        self.meshes = meshes
        self._members = {
            bit: _Members(*(np.array(values, dtype=np.int64) for values in arrays))
            for bit, arrays in lists.items()
        }

    def _watch(self, current: dict[int, Mesh]) -> None:
        """Hear about ``mesh.kind = ...`` on every mesh a ray may hit, and on no other."""
        for key, mesh in self._watched.items():
            if key not in current:
                watchers = mesh.__dict__.get("_watchers", [])
                if self._changes in watchers:
                    watchers.remove(self._changes)
        for key, mesh in current.items():
            if key not in self._watched:
                mesh.__dict__.setdefault("_watchers", []).append(self._changes)
        self._watched = current

    def _sources_changed(self) -> bool:
        """True when a file a geometry came from was replaced (a model hot-reloaded)."""
        return any(
            self.cache.get(mesh, self.source) is not geometry
            for mesh, geometry in zip(self.meshes, self.geometries, strict=True)
            if mesh.kind in ("heightmap", "model")
        )

    def _place(self, store: TransformStore, refit: bool) -> None:
        """World boxes and trees for every kind of target, from the store's matrices."""
        self._tick = store.tick
        self.geometries = [self.cache.get(m, self.source) for m in self.meshes]
        usable = np.array([g is not None for g in self.geometries] + [False], dtype=bool)
        boxes = [_box(g) for g in self.geometries] or [(np.zeros(3), np.zeros(3))]
        local_low = np.array([low for low, _ in boxes])
        local_high = np.array([high for _, high in boxes])
        groups: dict[RayMask, _Instances] = {}
        for bit, members in self._members.items():
            keep = usable[members.mesh]
            if not keep.any():
                continue
            entity, rows, mesh = members.entity[keep], members.rows[keep], members.mesh[keep]
            lows, highs = _world_boxes(store, rows, local_low[mesh], local_high[mesh])
            tree = None
            if len(entity) >= BRUTE_FORCE_INSTANCES:
                old = self._groups.get(bit)
                order = None
                if refit and old is not None and old.tree is not None:
                    order = old.tree.order if old.tree.count == len(entity) else None
                tree = BoxTree.build(lows, highs, order)
            groups[bit] = _Instances(entity, rows, mesh, lows.T.copy(), highs.T.copy(), tree)
        self._groups = groups

    # ---- casting -----------------------------------------------------------------------

    def _cast_group(
        self,
        group: _Instances,
        origins: np.ndarray,
        directions: np.ndarray,
        best: LocalHits,
        entity: np.ndarray,
        skip: np.ndarray | None,
        back_faces: bool,
    ) -> np.ndarray:
        """Test one kind of target; update ``best`` and ``entity``; return the rays it won."""
        rays, instances, entry = group.candidates(origins, directions, best.t)
        if skip is not None and rays.size:
            keep = ~np.isin(group.entity[instances], skip)
            rays, instances, entry = rays[keep], instances[keep], entry[keep]

        def test(r: np.ndarray, k: np.ndarray, limit: np.ndarray) -> LocalHits:
            return self._test_instances(group, origins[r], directions[r], k, limit, back_faces)

        hits, winner = nearest_in_waves(rays, instances, entry, len(origins), best.t, test)
        won = winner >= 0
        best.take(hits)
        entity[won] = group.entity[winner[won]]
        return won

    def _test_instances(
        self,
        group: _Instances,
        origins: np.ndarray,
        directions: np.ndarray,
        instances: np.ndarray,
        limit: np.ndarray,
        back_faces: bool,
    ) -> LocalHits:
        """One row per (ray, instance) pair: the ray in the instance's space, its mesh's hit."""
        out = LocalHits.none(len(instances))
        kinds = group.geometry[instances]
        store = self.world.transforms
        for g in np.unique(kinds).tolist():
            geometry = self.geometries[g]
            assert geometry is not None
            pick = np.flatnonzero(kinds == g)
            matrices = store.world_rows[group.rows[instances[pick]]].astype(np.float64)
            inverse = np.linalg.inv(matrices[:, :, :3])
            local_o = np.einsum("nij,nj->ni", inverse, origins[pick] - matrices[:, :, 3])
            local_d = np.einsum("nij,nj->ni", inverse, directions[pick])
            hits = geometry.intersect(local_o, local_d, limit[pick], back_faces)
            out.t[pick] = hits.t
            out.item[pick] = hits.item
            # Face normals go to the world by the inverse transpose, so they stay
            # perpendicular (and outward) under any scale, a mirroring one included.
            out.normal[pick] = np.einsum("nji,nj->ni", inverse, hits.normal)
            out.front[pick] = hits.front
        return out

    def _result(
        self,
        origins: np.ndarray,
        directions: np.ndarray,
        best: LocalHits,
        entity: np.ndarray,
        kind: np.ndarray,
    ) -> RayHits:
        hit = entity >= 0
        distance = np.where(hit, best.t, np.inf)
        along = np.where(hit, best.t, 0.0)[:, None]
        point = np.where(hit[:, None], origins + directions * along, 0.0)
        length = np.linalg.norm(best.normal, axis=1)
        normal = np.where(hit[:, None], best.normal / np.maximum(length, 1e-300)[:, None], 0.0)
        return RayHits(
            entity=entity,
            point=point,
            normal=normal,
            distance=distance,
            kind=np.where(hit, kind, 0),
            front=best.front & hit,
            triangle=np.where(hit, best.item, -1),
        )


def _world_boxes(
    store: TransformStore, rows: np.ndarray, low: np.ndarray, high: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World axis-aligned boxes of local boxes (n, 3) under the rows' world matrices."""
    matrices = store.world_rows[rows].astype(np.float64)
    centre, extent = (low + high) / 2.0, (high - low) / 2.0
    world_centre = np.einsum("nij,nj->ni", matrices[:, :, :3], centre) + matrices[:, :, 3]
    world_extent = np.einsum("nij,nj->ni", np.abs(matrices[:, :, :3]), extent)
    return world_centre - world_extent, world_centre + world_extent


def _box(geometry: Geometry | None) -> tuple[np.ndarray, np.ndarray]:
    if geometry is None:
        return np.zeros(3), np.zeros(3)
    return geometry.low, geometry.high
