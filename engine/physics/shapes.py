"""Colliders as arrays: their shapes in their entity's space, then in the world.

Every collider is a row: a kind (round: a sphere or capsule, a segment with a radius;
box; mesh), its sizes in the entity's own space (fitted once from the mesh's bounds
where the scene left them at 0) and its world shape, recomputed in bulk for just the
rows whose transform (or collider) changed. The same world shapes feed the broad phase
(their boxes) and the narrow phase (:func:`gather` takes the rows of one side of many
pairs).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from engine.components import Character, Collider, Mesh, Terrain, Transform
from engine.queries.geometry import Geometry, GeometryCache, GeometrySource
from engine.world import World

log = logging.getLogger(__name__)

ROUND, BOX, MESH, NONE = 0, 1, 2, 3  # kinds: NONE is a mesh collider with no triangles
ALL_LAYERS = -1  # a mask that meets every layer


@dataclass
class Shapes:
    """World shapes of some rows (or of one side of some pairs), each field (n, ...)."""

    kind: np.ndarray
    centre: np.ndarray  # (n, 3)
    rotation: np.ndarray  # (n, 3, 3): unit axes as columns (boxes)
    half: np.ndarray  # (n, 3): half edge lengths along them (boxes)
    seg_a: np.ndarray  # (n, 3): the core segment's ends (spheres: both the centre)
    seg_b: np.ndarray
    radius: np.ndarray  # (n,)
    matrix: np.ndarray  # (n, 3, 4): the entity's world matrix (meshes)
    geometry: np.ndarray  # (n,) index into ColliderSet.geometries, -1 for none

    @classmethod
    def zeros(cls, count: int) -> Shapes:
        return cls(
            np.full(count, NONE, dtype=np.int64),
            np.zeros((count, 3)),
            np.tile(np.identity(3), (count, 1, 1)),
            np.zeros((count, 3)),
            np.zeros((count, 3)),
            np.zeros((count, 3)),
            np.zeros(count),
            np.zeros((count, 3, 4)),
            np.full(count, -1, dtype=np.int64),
        )

    def take(self, rows: np.ndarray) -> Shapes:
        return Shapes(*(getattr(self, name)[rows] for name in _FIELDS))

    def put(self, rows: np.ndarray, other: Shapes) -> None:
        for name in _FIELDS:
            getattr(self, name)[rows] = getattr(other, name)


_FIELDS = ("kind", "centre", "rotation", "half", "seg_a", "seg_b", "radius", "matrix", "geometry")


_ROW_ARRAYS = ("entity", "rows", "trigger", "terrain", "layer", "mask", "local_kind")
_ROW_VECTORS = ("local_centre", "local_half", "lows", "highs")


@dataclass
class ColliderSet:
    """The colliders of a world, one row each. Rows are stable: a collider keeps its row
    while it exists, a new one takes a free row or a new one at the end, and a row whose
    collider went is dead (entity -1, an empty box) until it is reused, so the broad
    phase and the kept answers, which name rows, stay valid as entities come and go.
    ``revision`` counts the changes of which colliders exist and what they are."""

    entity: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    rows: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))  # store rows
    colliders: list[Collider | None] = field(default_factory=list)
    transforms: list[Transform | None] = field(default_factory=list)
    trigger: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    terrain: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))  # on a Terrain
    layer: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))  # one bit
    mask: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    local_kind: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    local_centre: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    # Boxes: half edges; round shapes: (radius, half height, 1 for a capsule); meshes: (index,)
    local_half: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    geometries: list[Geometry | None] = field(default_factory=list)
    world: Shapes = field(default_factory=lambda: Shapes.zeros(0))
    lows: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    highs: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    slots: dict[int, int] = field(default_factory=dict)  # id(collider) -> row
    free: list[int] = field(default_factory=list)
    revision: int = 0

    def __len__(self) -> int:
        return int(self.entity.shape[0])

    @property
    def live(self) -> np.ndarray:
        return self.entity >= 0

    def grow(self, count: int) -> None:
        """``count`` more rows at the end, dead until taken."""
        old = len(self)
        for name in _ROW_ARRAYS:
            array = getattr(self, name)
            setattr(self, name, np.concatenate([array, np.zeros(count, dtype=array.dtype)]))
        for name in _ROW_VECTORS:
            setattr(self, name, np.concatenate([getattr(self, name), np.zeros((count, 3))]))
        self.colliders.extend([None] * count)
        self.transforms.extend([None] * count)
        more = Shapes.zeros(count)
        self.world = Shapes(
            *(np.concatenate([getattr(self.world, n), getattr(more, n)]) for n in _FIELDS)
        )
        self.free.extend(range(old + count - 1, old - 1, -1))  # lowest rows first
        self._kill(np.arange(old, old + count))

    def _kill(self, rows: np.ndarray) -> None:
        self.entity[rows] = -1
        self.trigger[rows] = False
        self.local_kind[rows] = NONE
        self.world.kind[rows] = NONE
        self.lows[rows], self.highs[rows] = np.inf, -np.inf
        for row in rows.tolist():
            self.colliders[row] = None
            self.transforms[row] = None

    def remove(self, rows: list[int]) -> None:
        """The colliders of these rows went: their rows die and become free."""
        if rows:
            self._kill(np.array(rows, dtype=np.int64))
            self.free.extend(rows)


class Layers:
    """Layer names to bits, numbered as they are first seen (63 at most)."""

    def __init__(self) -> None:
        self.bits: dict[str, int] = {}

    def bit(self, name: str) -> int:
        if name not in self.bits:
            if len(self.bits) >= 63:
                raise ValueError(f"collider layer {name!r}: a world has at most 63 layers")
            self.bits[name] = 1 << len(self.bits)
        return self.bits[name]

    def mask(self, names: list[str]) -> int:
        if not names:
            return ALL_LAYERS
        out = 0
        for name in names:
            out |= self.bit(name)
        return out


Member = tuple[int, Collider]


def members(world: World, capsules: dict[int, Collider]) -> list[Member]:
    """Every (entity, collider) a world's physics knows: its colliders (esper's cached
    list, one component: cheaper to remake than a query of two), and every character
    without one as its capsule (kept in ``capsules`` by entity, so it stays the same
    object, and never added to the world: a saved scene does not get it)."""
    found: list[Member] = list(world.component_list(Collider))
    characters = set()
    for entity, character in world.component_list(Character):
        if world.try_component(entity, Collider) is None:
            characters.add(entity)
            found.append((entity, _capsule(capsules, entity, character)))
    for gone in [e for e in capsules if e not in characters]:
        del capsules[gone]
    return found


def collect(
    world: World,
    layers: Layers,
    cache: GeometryCache,
    source: GeometrySource | None,
    found: ColliderSet,
    current: list[Member],
    refit: set[int] = frozenset(),  # type: ignore[assignment]
) -> np.ndarray:
    """Bring ``found`` to the ``current`` members (those with a transform): new colliders
    take rows and are fitted, gone ones free theirs, kept ones stay as they are, but
    those whose ids are in ``refit`` (assigned to) or whose transform was replaced are
    fitted again. Returns every row that changed; their shapes are placed."""
    now = {id(collider): (entity, collider) for entity, collider in current}
    slots = found.slots
    gone = [row for key, row in slots.items() if key not in now]
    for key in [key for key in slots if key not in now]:
        del slots[key]
    found.remove(gone)
    changed = list(gone)
    for key in [key for key in now if key not in slots] + list(refit & slots.keys()):
        entity, collider = now[key]
        transform = world.try_component(entity, Transform)
        if transform is None:
            continue  # a collider without a transform is nowhere
        row = slots.get(key)
        if row is None:
            if not found.free:
                found.grow(max(len(found) // 2, 16))
            row = slots[key] = found.free.pop()
        changed.append(_take_row(world, layers, cache, source, found, row, entity, collider))
    changed += _replaced_transforms(world, layers, cache, source, found)
    if changed:
        found.revision += 1
    rows = np.unique(np.array(changed, dtype=np.int64))
    place(found, world, rows)
    return rows


def _replaced_transforms(
    world: World,
    layers: Layers,
    cache: GeometryCache,
    source: GeometrySource | None,
    found: ColliderSet,
) -> list[int]:
    """Rows whose entity's transform is no longer the one they read (a transform
    replaced): fitted again with the entity's transform now."""
    live = np.flatnonzero(found.live)
    owners = world.transforms.owners(found.rows[live].tolist())
    stale = [
        int(row)
        for row, owner in zip(live.tolist(), owners, strict=True)
        if owner is not found.transforms[row]
    ]
    for row in stale:
        collider = found.colliders[row]
        assert collider is not None
        _take_row(world, layers, cache, source, found, row, int(found.entity[row]), collider)
    return stale


def _take_row(
    world: World,
    layers: Layers,
    cache: GeometryCache,
    source: GeometrySource | None,
    found: ColliderSet,
    row: int,
    entity: int,
    collider: Collider,
) -> int:
    """Give ``row`` to an entity's collider (its transform adopted) and fit it."""
    transform = world.component(entity, Transform)
    found.rows[row] = world.transforms.adopt(transform)
    found.transforms[row] = transform
    _fit_row(world, layers, cache, source, found, row, entity, collider)
    return row


def _fit_row(
    world: World,
    layers: Layers,
    cache: GeometryCache,
    source: GeometrySource | None,
    found: ColliderSet,
    row: int,
    entity: int,
    collider: Collider,
) -> None:
    """One collider's row: what it is, and its sizes fitted in its entity's space."""
    found.entity[row] = entity
    found.colliders[row] = collider
    found.trigger[row] = collider.trigger
    found.terrain[row] = world.try_component(entity, Terrain) is not None
    found.layer[row] = layers.bit(collider.layer)
    found.mask[row] = layers.mask(list(collider.mask))
    mesh = world.try_component(entity, Mesh)
    geometry = cache.get(mesh, source) if mesh is not None else None
    kind, centre, half = fit(world, entity, collider, geometry)
    found.local_kind[row], found.local_centre[row], found.local_half[row] = kind, centre, half
    if kind == MESH and geometry is not None:
        known = [k for k, g in enumerate(found.geometries) if g is geometry]
        if not known:
            found.geometries.append(geometry)
        found.local_half[row, 0] = known[0] if known else len(found.geometries) - 1


def _capsule(made: dict[int, Collider], entity: int, character: Character) -> Collider:
    """A character's capsule collider (layer ``character``), made again if it changed."""
    found = made.get(entity)
    if found is None or (found.radius, found.height) != (character.radius, character.height):
        found = made[entity] = Collider(
            shape="capsule",
            radius=character.radius,
            height=character.height,
            offset=(0.0, character.height / 2.0, 0.0),
            layer="character",
        )
    return found


def fit(
    world: World, entity: int, collider: Collider, geometry: Geometry | None
) -> tuple[int, np.ndarray, np.ndarray]:
    """(kind, local centre, local sizes) of one collider: boxes their half edges, round
    shapes (radius, half height, 1 for a capsule), meshes nothing (the geometry index)."""
    offset = np.asarray(collider.offset, np.float64)
    if collider.shape == "mesh":
        if geometry is None:
            _say_once(world, entity, "is a mesh collider on an entity with no triangles")
            return NONE, offset, np.zeros(3)
        return MESH, offset, np.zeros(3)
    size = np.asarray(collider.size, np.float64)
    if collider.shape == "box":
        fits = not size.any()
    elif collider.shape == "sphere":
        fits = collider.radius <= 0.0
    else:
        fits = collider.radius <= 0.0 or collider.height <= 0.0
    low, high = -np.ones(3) * 0.5, np.ones(3) * 0.5
    if geometry is not None:
        low, high = np.asarray(geometry.low, np.float64), np.asarray(geometry.high, np.float64)
    elif fits:
        _say_once(world, entity, "has a collider with sizes left out and no mesh: a unit shape")
    centre = offset + ((low + high) / 2.0 if fits else 0.0)
    extent = (high - low) / 2.0
    if collider.shape == "box":
        half = size / 2.0 if size.any() else extent
        return BOX, centre, half
    if collider.shape == "sphere":
        radius = collider.radius if collider.radius > 0.0 else float(extent.max())
        return ROUND, centre, np.array([radius, 0.0, 0.0])
    radius = collider.radius if collider.radius > 0.0 else float(max(extent[0], extent[2]))
    height = collider.height if collider.height > 0.0 else float(2.0 * extent[1])
    return ROUND, centre, np.array([radius, height / 2.0, 1.0])  # 1: a capsule


def place(found: ColliderSet, world: World, which: np.ndarray) -> None:
    """World shapes and boxes of rows ``which`` from the transform store's matrices (dead
    rows keep their empty boxes)."""
    which = which[found.entity[which] >= 0]
    if which.size == 0:
        return
    matrix = world.transforms.world_rows[found.rows[which]].astype(np.float64)
    linear, move = matrix[:, :, :3], matrix[:, :, 3]
    kind = found.local_kind[which]
    centre = np.einsum("nij,nj->ni", linear, found.local_centre[which]) + move
    half_local = found.local_half[which]
    columns = np.linalg.norm(linear, axis=1)  # how far each local axis stretches
    shapes = Shapes.zeros(which.size)
    shapes.kind, shapes.centre, shapes.matrix = kind, centre, matrix
    box = kind == BOX
    axes = linear * np.where(box[:, None], half_local, 1.0)[:, None, :]
    length = np.linalg.norm(axes, axis=1)
    shapes.rotation = np.where(box[:, None, None], axes / np.maximum(length, 1e-30)[:, None, :], 0)
    shapes.half = np.where(box[:, None], length, 0.0)
    round_ = kind == ROUND
    spread = np.maximum(columns[:, 0], columns[:, 2])
    capsule = round_ & (half_local[:, 2] > 0.0)
    shapes.radius = np.where(
        round_, half_local[:, 0] * np.where(capsule, spread, columns.max(axis=1)), 0.0
    )
    # A capsule's ends: its half height (scaled by the Y axis) less its world radius.
    core = np.maximum(half_local[:, 1] * columns[:, 1] - shapes.radius, 0.0)
    unit_y = linear[:, :, 1] / np.maximum(columns[:, 1], 1e-30)[:, None]
    along = unit_y * np.where(capsule, core, 0.0)[:, None]
    shapes.seg_a, shapes.seg_b = centre - along, centre + along
    mesh = kind == MESH
    shapes.geometry = np.where(mesh, half_local[:, 0].astype(np.int64), -1)
    lows, highs = _boxes(found, shapes, axes, linear, move)
    found.world.put(which, shapes)
    found.lows[which], found.highs[which] = lows, highs


def _boxes(
    found: ColliderSet, shapes: Shapes, axes: np.ndarray, linear: np.ndarray, move: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World axis-aligned boxes of the shapes (empty ones: an inverted box, never met)."""
    kind = shapes.kind
    extent = np.abs(axes).sum(axis=2)
    lows, highs = shapes.centre - extent, shapes.centre + extent
    round_ = kind == ROUND
    r = shapes.radius[:, None]
    ends_low = np.minimum(shapes.seg_a, shapes.seg_b) - r
    ends_high = np.maximum(shapes.seg_a, shapes.seg_b) + r
    lows = np.where(round_[:, None], ends_low, lows)
    highs = np.where(round_[:, None], ends_high, highs)
    for k in np.flatnonzero(kind == MESH):
        geometry = found.geometries[int(shapes.geometry[k])]
        assert geometry is not None
        low, high = np.asarray(geometry.low, np.float64), np.asarray(geometry.high, np.float64)
        middle, half = (low + high) / 2.0, (high - low) / 2.0
        world_middle = linear[k] @ middle + move[k]
        world_half = np.abs(linear[k]) @ half
        lows[k], highs[k] = world_middle - world_half, world_middle + world_half
    empty = kind == NONE
    lows[empty], highs[empty] = np.inf, -np.inf
    return lows, highs


def _say_once(world: World, entity: int, what: str) -> None:
    from engine.queries import entity_label

    key = f"collider:{entity}:{what}"
    if key not in world.said:
        world.said.add(key)
        log.warning("%s %s", entity_label(world, entity), what)
