"""Automatic instanced batching for mesh passes, with per-instance frustum culling.

Entities that share a mesh and a material signature (program, textures, uniforms, render
state: everything but the per-instance colour) are drawn by one instanced draw, however
many there are. Python never walks the entities on a frame where nothing structural
happened:

- membership is rebuilt only when esper's cached query list is a new object (an entity or
  component was added or removed somewhere) or a watched component was assigned to
  (:class:`~engine.components.Watched`);
- matrices come from the world's :class:`~engine.transform_store.TransformStore` (built in
  bulk, uploaded where they changed, see ``engine/resources/instance_texture.py``);
- culling tests every instance's bounding sphere against the frustum in one numpy call,
  and is skipped when neither the camera nor any instance moved;
- opaque instances are drawn nearest first (batches by their nearest member), so on a
  renderer that tests depth early a hidden fragment is not shaded;
- what a frame draws is one buffer of per-instance records per pass (:class:`InstanceBuffer`:
  model matrix rows and colour, gathered from the store in one numpy indexing), rewritten
  only when the visible set or a visible instance changed; each batch draws a range of it.

Translucent batches are sorted back to front every frame and cut into runs of the same
batch, so they interleave correctly with other passes' translucent draws.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from functools import partial
from typing import Any, ClassVar

import moderngl
import numpy as np

from engine.components import Material, Mesh, PassMarker, Transform, Watched
from engine.render.binding import (
    DrawCall,
    apply_frame,
    apply_frame_lights,
    apply_material,
    material_state,
    set_uniform,
)
from engine.render.culling import frustum_planes, spheres_visible
from engine.render.frame import Frame, with_defines
from engine.render.pass_base import Phase
from engine.render.prepared import PreparedPass
from engine.render.state import RenderState
from engine.render.static_batches import (
    CELL,
    Group,
    cell_of,
    merged_vertices,
    upload_group,
)
from engine.transform_store import TransformStore
from engine.world import World

log = logging.getLogger(__name__)

# Built-in meshes that are closed surfaces: seen from outside, no back face ever shows.
CLOSED = frozenset({"cube", "sphere"})


def sync_transforms(frame: Frame) -> TransformStore:
    """The frame's transform store, synced once per frame (by whichever pass asks first).

    The sync adopts transforms added behind the world's back, lets go of removed ones
    and rebuilds the matrices that changed since the last frame.
    """
    store = frame.world.transforms
    if frame.__dict__.get("_synced") is not store:
        store.follow(frame.world.component_list(Transform))
        store.sync()
        frame.__dict__["_synced"] = store
    return store


class InstanceBuffer:
    """A pass's per-instance records for this frame: model rows and colour, 64 bytes each.

    :meth:`set` names the store rows to draw, in draw order; :meth:`bind` gathers their
    records from the store and uploads them (once, at the first draw that needs them),
    then points the instanced attributes of a vertex array at one batch's range. GL 3.3
    has no base instance, so the range is chosen by the attribute offset instead.
    """

    ATTRIBUTES = ("in_instance_r0", "in_instance_r1", "in_instance_r2", "in_instance_colour")
    RECORD_BYTES = 64

    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx
        self.buffer: moderngl.Buffer | None = None
        self._rows = np.zeros(0, dtype=np.int64)
        self._store: TransformStore | None = None
        self._pending = False
        self.uploads = 0

    def set(self, rows: np.ndarray, store: TransformStore) -> None:
        self._rows = rows
        self._store = store
        self._pending = True

    def bind(self, vao: moderngl.VertexArray, program: moderngl.Program, base: int) -> None:
        if self._pending:
            self._upload()
        assert self.buffer is not None
        offset = base * self.RECORD_BYTES
        for index, name in enumerate(self.ATTRIBUTES):
            member = program.get(name, None)
            if isinstance(member, moderngl.Attribute):
                vao.bind(
                    member.location,
                    "f",
                    self.buffer,
                    "4f",
                    offset=offset + 16 * index,
                    stride=self.RECORD_BYTES,
                    divisor=1,
                )

    def _upload(self) -> None:
        assert self._store is not None
        records = np.ascontiguousarray(self._store.instance_data[self._rows])
        size = max(records.nbytes, self.RECORD_BYTES)
        if self.buffer is None or self.buffer.size < size:
            if self.buffer is not None:
                self.buffer.release()
            capacity = 1 << (size - 1).bit_length()  # grow by doubling
            self.buffer = self.ctx.buffer(reserve=capacity, dynamic=True)
        if records.nbytes:
            self.buffer.write(records.tobytes())
        self._pending = False
        self.uploads += 1

    @property
    def nbytes(self) -> int:
        return 0 if self.buffer is None else self.buffer.size

    def release(self) -> None:
        if self.buffer is not None:
            self.buffer.release()
            self.buffer = None
        self._pending = False


@dataclass
class Batch:
    """Entities drawn together: one mesh, one material signature, one render state.

    ``mesh`` and ``material`` are copies made when the batch was formed, so a member
    changing its own material later (and moving to another batch) cannot change how the
    rest are drawn.
    """

    id: int
    key: tuple[Any, ...]
    mesh: Mesh
    material: Material
    program: str
    uniforms: dict[str, Any]
    state: RenderState
    phase: Phase
    centre: np.ndarray  # bounding sphere of the mesh, in its own space
    radius: float
    members: int = 0
    # A double-sided batch of a closed mesh: the same batch with back faces culled, drawn
    # for the members the eye is outside of (their back faces can never show).
    outside: Batch | None = None


def freeze(value: Any) -> Any:
    """A hashable stand-in for a uniform value (numbers, sequences, arrays, dicts)."""
    if isinstance(value, np.ndarray):
        return ("array", value.shape, tuple(value.ravel().tolist()))
    if isinstance(value, dict):
        return tuple(sorted((k, freeze(v)) for k, v in value.items()))
    if isinstance(value, list | tuple):
        return tuple(freeze(v) for v in value)
    return value


def material_signature(material: Material) -> tuple[Any, ...]:
    """Everything about a material that a batch shares: all but its colour (cached)."""
    cached = material.__dict__.get("_key")
    if cached is None:
        cached = (
            material.program,
            tuple(sorted(material.textures.items())),
            tuple(sorted(material.cubemaps.items())),
            freeze(material.uniforms),
            material.blend,
            material.depth_write,
            np.asarray(material.texture_matrix, dtype=np.float32).tobytes(),
            material.double_sided,
            float(material.alpha_cutoff),
            material.mirrored,
            tuple(sorted(material.samplers.items())),
            bool(material.cast_shadows),
            bool(material.receive_shadows),
        )
        material.__dict__["_key"] = cached
    return cached


def mesh_signature(mesh: Mesh) -> str:
    cached = mesh.__dict__.get("_key")
    if cached is None:
        cached = mesh.__dict__["_key"] = mesh.key()
    return cached


def copy_material(material: Material) -> Material:
    return Material(
        program=material.program,
        textures=dict(material.textures),
        cubemaps=dict(material.cubemaps),
        uniforms=dict(material.uniforms),
        blend=material.blend,
        depth_write=material.depth_write,
        texture_matrix=np.array(material.texture_matrix, dtype=np.float32),
        colour=material.colour,
        double_sided=material.double_sided,
        alpha_cutoff=material.alpha_cutoff,
        mirrored=material.mirrored,
        samplers=dict(material.samplers),
        cast_shadows=material.cast_shadows,
        receive_shadows=material.receive_shadows,
    )


@dataclass
class _View:
    """What a pass keeps per view of the scene (the player's, a reflection, a probe face):
    the last plan and the instance buffer its draws read."""

    buffer: InstanceBuffer
    key: tuple[Any, ...] | None = None
    plan: list[tuple[Batch, int, int, float]] = field(default_factory=list)
    groups: list[Group] = field(default_factory=list)  # static groups in view, nearest first


@dataclass
class _Members:
    """Per-member arrays of one pass (structure of arrays, grown by doubling)."""

    entity: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    rows: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    batch: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    local: np.ndarray = field(default_factory=lambda: np.zeros((0, 4), dtype=np.float64))
    since: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))  # frame
    grouped: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    count: int = 0

    def arrays(self) -> tuple[np.ndarray, ...]:
        return (self.entity, self.rows, self.batch, self.local, self.since, self.grouped)

    def grow(self, needed: int) -> None:
        capacity = self.rows.shape[0]
        if needed <= capacity:
            return
        new = max(needed, 2 * capacity, 64)
        self.entity = _resized(self.entity, new)
        self.rows = _resized(self.rows, new)
        self.batch = _resized(self.batch, new)
        self.local = _resized(self.local, new)
        self.since = _resized(self.since, new)
        self.grouped = _resized(self.grouped, new)


def _resized(array: np.ndarray, rows: int) -> np.ndarray:
    out = np.zeros((rows, *array.shape[1:]), dtype=array.dtype)
    out[: array.shape[0]] = array
    return out


class InstancedMeshPass(PreparedPass):
    """A pass drawing mesh entities as automatically instanced, culled batches.

    Subclasses set ``name``, ``query`` (Transform, Mesh, Material first, then any marker
    such as ``Reflective``), ``programs``, and optionally ``marker`` (the
    :class:`~engine.components.PassMarker` type the pass draws; None means "entities
    with no marker at all", which is the lit pass). Hooks: :meth:`instance_colour` (what
    may differ per instance), :meth:`batch_uniforms` (uniforms a batch shares, part of its
    signature), :meth:`program_for`. Shaders include ``include/surface_instanced.vert.glsl``
    (or ``include/instance.vert.glsl`` for their own vertex stage).
    """

    query: ClassVar[tuple[type, ...]] = (Transform, Mesh, Material)
    marker: ClassVar[type[PassMarker] | None] = None
    # True: the pass's programs include include/sun.glsl and get the sun's defines
    # (Frame.shading_program); a plugin pass opts in the same way.
    receives_sun: ClassVar[bool] = False
    # True: members still for ``settle_frames`` frames are merged into static groups
    # (engine/render/static_batches.py); the pass's programs must take ``STATIC``.
    static_batching: ClassVar[bool] = False

    def __init__(self) -> None:
        super().__init__()
        self.culling = True  # False draws every member (for comparisons and debugging)
        # Opaque instances nearest first, batches by their nearest member: on a CPU
        # renderer a fragment behind one already drawn fails the depth test before it
        # is shaded. Costs an argsort when the plan is remade (something moved).
        self.front_to_back = True
        # A double-sided (the default) cube or sphere the eye is outside of draws with back
        # faces culled: the same picture, half the triangles rasterised (issue 22: the
        # naive 10,000 cubes drew 2x what Panda3D's did).
        self.cull_closed = True
        # Frames a member holds still before it joins a static group; 0 (the default)
        # keeps every member instanced. Opt in: on llvmpipe merging paid 0.82-0.97x with
        # everything in view and cost 1.02-1.46x where most of the field is culled
        # (README, "Static batching"); 30 is a reasonable setting.
        self.settle_frames = 0
        self.static_cell = CELL  # world units a side of a static group's cell
        self._reset_state()

    def _reset_state(self) -> None:
        self._world: World | None = None
        self._seen: object = None
        self._members = _Members()
        self._entities: list[int] = []
        self._index: dict[int, int] = {}
        self._components: list[tuple[Any, ...]] = []
        self._users: dict[int, list[int]] = {}  # id(component) -> member entities
        self._watched: dict[int, Watched] = {}
        self._changes: dict[int, Watched] = {}
        self._batches: dict[tuple[Any, ...], Batch] = {}
        self._by_id: dict[int, Batch] = {}
        self._next_id = 0
        self._revision = 0  # grows with every membership change
        self._views: dict[str, _View] = getattr(self, "_views", {})
        for view in self._views.values():
            view.key = None
        self._blended_members = 0
        for group in getattr(self, "_groups", {}).values():
            group.release()
        self._groups: dict[tuple[int, tuple[int, int, int]], Group] = {}
        self._group_of: dict[int, tuple[int, tuple[int, int, int]]] = {}
        self._group_revision = 0
        self._frames = 0
        self._tick_seen = -1
        self._mesh_data: dict[int, Any] = {}  # batch id -> its MeshData, or None: not mergeable
        self.group_builds = 0  # groups (re)built, for tests

    # ---- hooks -----------------------------------------------------------------------

    def instance_colour(self, components: tuple[Any, ...]) -> tuple[float, ...]:
        """The colour this entity's instance gets (default: its material's colour)."""
        return components[2].colour

    def batch_uniforms(self, components: tuple[Any, ...]) -> dict[str, Any]:
        """Uniforms every member of the batch shares; they are part of its signature."""
        return {}

    def program_for(self, material: Material) -> str:
        return material.program

    # ---- the pass --------------------------------------------------------------------

    def setup(self, ctx: moderngl.Context, resources: Any) -> None:
        super().setup(ctx, resources)

    def draws(self, frame: Frame) -> list[DrawCall]:
        if self._world is not frame.world:
            self._forget_world()
            self._world = frame.world
        sync_transforms(frame)
        rows = frame.world.query(*self.query)
        if rows is not self._seen:
            self._follow(rows, frame.world)
            self._seen = rows
        if self._changes:
            self._refresh_changed()
        if self.static_batching and frame.view_name == "main" and not frame.shadow_caster:
            self._frames += 1
            self._settle(frame)
        view = self._views.get(frame.view_name)
        if view is None:
            view = self._views[frame.view_name] = _View(InstanceBuffer(frame.ctx))
        plan = self._plan_frame(frame, view)
        calls = [self._draw_group(frame, group) for group in view.groups]
        return calls + [self._draw(frame, view, *item) for item in plan]

    def release(self) -> None:
        self._forget_world()
        for view in self._views.values():
            view.buffer.release()
        self._views.clear()
        super().release()

    def stats(self) -> dict[str, int]:
        """Members and batches now held (for tests and the stats overlay)."""
        return {"instances": self._members.count, "batches": len(self._batches)}

    def static_groups(self) -> int:
        """Static groups now held (merged still members; see ``settle_frames``)."""
        return len(self._groups)

    def instance_bytes(self) -> int:
        """GPU bytes of the per-view instance buffers this pass holds."""
        views = sum(view.buffer.nbytes for view in self._views.values())
        return views + sum(group.nbytes for group in self._groups.values())

    # ---- membership ------------------------------------------------------------------

    def _marked(self, world: World) -> set[int]:
        """Entities carrying any pass marker: the lit pass (``marker`` None) skips them."""
        marked: set[int] = set()
        for kind in _marker_types():
            marked.update(entity for entity, _ in world.component_list(kind))
        return marked

    def _follow(self, rows: list[tuple[int, tuple[Any, ...]]], world: World) -> None:
        """Bring membership in line with esper's query result (a structural change)."""
        marked = self._marked(world) if self.marker is None else set()
        current = {entity: comps for entity, comps in rows if entity not in marked}
        for entity in [e for e in self._index if e not in current]:
            self._remove(entity)
        for entity, comps in current.items():
            index = self._index.get(entity)
            if index is None:
                self._add(entity, comps)
            elif any(a is not b for a, b in zip(comps, self._components[index], strict=True)):
                self._remove(entity)
                self._add(entity, comps)

    def _add(self, entity: int, comps: tuple[Any, ...]) -> None:
        assert self._world is not None
        store = self._world.transforms
        transform = comps[0]
        row = store.adopt(transform)
        batch = self._batch_for(comps)
        members = self._members
        members.grow(members.count + 1)
        index = members.count
        members.count += 1
        members.entity[index] = entity
        members.rows[index] = row
        members.batch[index] = batch.id
        members.local[index, :3] = batch.centre
        members.local[index, 3] = batch.radius
        members.since[index] = self._frames
        members.grouped[index] = False
        batch.members += 1
        if batch.phase is Phase.TRANSPARENT:
            self._blended_members += 1
        self._entities.append(entity)
        self._index[entity] = index
        self._components.append(comps)
        store.set_colours(np.array([row]), np.array([self.instance_colour(comps)]))
        for component in comps[1:]:
            if isinstance(component, Watched):
                self._watch(component, entity)
        self._revision += 1

    def _remove(self, entity: int) -> None:
        index = self._index.pop(entity)
        members = self._members
        last = members.count - 1
        comps = self._components[index]
        if members.grouped[index]:
            self._ungroup(entity)
        batch = self._by_id[int(members.batch[index])]
        batch.members -= 1
        if batch.phase is Phase.TRANSPARENT:
            self._blended_members -= 1
        if batch.members == 0:
            del self._batches[batch.key]
            del self._by_id[batch.id]
        if index != last:  # move the last member into the hole
            moved = self._entities[last]
            for array in members.arrays():
                array[index] = array[last]
            self._entities[index] = moved
            self._components[index] = self._components[last]
            self._index[moved] = index
        self._entities.pop()
        self._components.pop()
        members.count -= 1
        for component in comps[1:]:
            if isinstance(component, Watched):
                self._unwatch(component, entity)
        self._revision += 1

    def _watch(self, component: Watched, entity: int) -> None:
        key = id(component)
        users = self._users.setdefault(key, [])
        users.append(entity)
        if len(users) == 1:
            component.__dict__.setdefault("_watchers", []).append(self._changes)
            self._watched[key] = component

    def _unwatch(self, component: Watched, entity: int) -> None:
        key = id(component)
        users = self._users.get(key, [])
        if entity in users:
            users.remove(entity)
        if not users:
            self._users.pop(key, None)
            self._watched.pop(key, None)
            self._changes.pop(key, None)
            watchers = component.__dict__.get("_watchers", [])
            if self._changes in watchers:
                watchers.remove(self._changes)

    def _refresh_changed(self) -> None:
        """Members whose mesh, material or marker was assigned to: new batch or colour."""
        changed = dict(self._changes)
        self._changes.clear()
        entities = {e for key in changed for e in self._users.get(key, [])}
        assert self._world is not None
        store = self._world.transforms
        for entity in entities:
            index = self._index.get(entity)
            if index is None:
                continue
            comps = self._components[index]
            batch = self._by_id[int(self._members.batch[index])]
            if self._key_for(comps) != batch.key:
                self._remove(entity)
                self._add(entity, comps)
            else:
                row = np.array([self._members.rows[index]])
                store.set_colours(row, np.array([self.instance_colour(comps)]))

    def _forget_world(self) -> None:
        for key, component in list(self._watched.items()):
            watchers = component.__dict__.get("_watchers", [])
            if self._changes in watchers:
                watchers.remove(self._changes)
            self._watched.pop(key, None)
        self._reset_state()

    # ---- batches ---------------------------------------------------------------------

    def _key_for(self, comps: tuple[Any, ...]) -> tuple[Any, ...]:
        mesh, material = comps[1], comps[2]
        extra = self.batch_uniforms(comps)
        return (mesh_signature(mesh), material_signature(material), freeze(extra))

    def _batch_for(self, comps: tuple[Any, ...]) -> Batch:
        key = self._key_for(comps)
        batch = self._batches.get(key)
        if batch is not None:
            return batch
        mesh, material = comps[1], comps[2]
        assert self.resources is not None
        gpu = self.resources.mesh(mesh)
        state = material_state(material, self.state)
        phase = Phase.TRANSPARENT if material.blend else self.phase
        batch = Batch(
            id=self._next_id,
            key=key,
            mesh=Mesh(mesh.kind, mesh.source, dict(mesh.params)),
            material=copy_material(material),
            program=self.program_for(material),
            uniforms=dict(self.batch_uniforms(comps)),
            state=state,
            phase=phase,
            centre=np.array(gpu.centre, dtype=np.float64),
            radius=float(gpu.radius),
        )
        self._next_id += 1
        self._batches[key] = batch
        self._by_id[batch.id] = batch
        if material.double_sided and phase is not Phase.TRANSPARENT and mesh.kind in CLOSED:
            cull = "front" if material.mirrored else "back"
            batch.outside = replace(batch, id=self._next_id, state=state.but(cull=cull))
            self._next_id += 1
        return batch

    # ---- the frame's plan ------------------------------------------------------------

    def _plan_frame(self, frame: Frame, view: _View) -> list[tuple[Batch, int, int, float]]:
        """Cull, group by batch and sort translucent runs; reused while nothing moved."""
        members = self._members
        count = members.count
        counters = frame.counters
        if count == 0:
            view.plan = []
            view.groups = []
            return view.plan
        assert self._world is not None
        store = self._world.transforms
        view_projection = frame.view_projection()
        eye = np.asarray(frame.camera_position, dtype=np.float64)
        key = (
            view_projection.tobytes(),
            eye.tobytes(),
            store.tick,
            self.culling,
            self.front_to_back,
            self.cull_closed,
            self._revision,
            self._group_revision,
            frame.exclude,
        )
        if key != view.key:
            culls = self.cull_closed and not frame.shadow_caster
            reach = near_reach(frame.projection) if culls else -1.0
            view.plan = self._make_plan(view_projection, eye, store, view, frame.exclude, reach)
            view.key = key
        drawn = sum(item[2] for item in view.plan) + sum(len(g.entities) for g in view.groups)
        counters.batches += len({item[0].id for item in view.plan})
        counters.instances_culled += count - drawn
        return view.plan

    def _spheres(self, store: TransformStore) -> tuple[np.ndarray, np.ndarray]:
        """Every member's world bounding sphere, gathered from the store's matrices."""
        members = self._members
        count = members.count
        rows = members.rows[:count]
        centres = store.instance_data[rows, :3, 3].astype(np.float64)
        local = members.local[:count]
        off_centre = np.flatnonzero(local[:, :3].any(axis=1))
        if off_centre.size:  # meshes not centred on their own origin
            turn = store.instance_data[rows[off_centre], :3, :3]
            centres[off_centre] += np.einsum("nij,nj->ni", turn, local[off_centre, :3])
        return centres, local[:, 3] * store.scale_bound[rows]

    def _make_plan(
        self,
        view_projection: np.ndarray,
        eye: np.ndarray,
        store: TransformStore,
        view: _View,
        exclude: frozenset[int],
        reach: float = -1.0,
    ) -> list[tuple[Batch, int, int, float]]:
        """``reach``: how far the near plane's corners are from the eye; members of a
        closed mesh's batch farther than that from their sphere draw with back faces
        culled (negative: never, as in a shadow map, whose biases assume both sides)."""
        members = self._members
        count = members.count
        planes = frustum_planes(view_projection)
        centres, radii = self._spheres(store)
        if self.culling:
            shown = spheres_visible(planes, centres, radii)
        else:
            shown = np.ones(count, dtype=bool)
        if exclude:
            shown &= ~np.isin(members.entity[:count], np.fromiter(exclude, dtype=np.int64))
        if self._groups:
            view.groups, kept = self._groups_in_view(planes, eye, exclude)
            shown &= ~members.grouped[:count] | kept
        else:
            view.groups = []
        visible = np.flatnonzero(shown)
        batch_ids = members.batch[:count][visible]
        if batch_ids.size and batch_ids.min() != batch_ids.max():
            order = np.argsort(batch_ids, kind="stable")
            visible = visible[order]
            batch_ids = batch_ids[order]
        plan: list[tuple[Batch, int, int, float]] = []
        lists: list[np.ndarray] = []
        base = 0
        translucent: list[np.ndarray] = []
        opaque: list[tuple[float, Batch, np.ndarray]] = []
        if visible.size:
            starts = np.flatnonzero(np.diff(batch_ids, prepend=-1))
            ends = np.append(starts[1:], visible.size)
            for start, end in zip(starts.tolist(), ends.tolist(), strict=True):
                batch = self._by_id[int(batch_ids[start])]
                picked = visible[start:end]
                if batch.phase is Phase.TRANSPARENT:
                    translucent.append(picked)
                    continue
                split = _outside_split(
                    batch, picked, centres, radii, eye, reach, partial(_mirrors, store, members)
                )
                for part, drawn_as in split:
                    if self.front_to_back:
                        part, nearest = _nearest_first(part, centres, radii, eye)
                    else:
                        nearest = 0.0
                    opaque.append((nearest, drawn_as, part))
        opaque.sort(key=lambda item: item[0])  # stable: ties keep batch order
        for _nearest, batch, picked in opaque:
            lists.append(members.rows[picked])
            plan.append((batch, base, picked.size, 0.0))
            base += picked.size
        if translucent:
            picked = np.concatenate(translucent)
            distance = np.linalg.norm(centres[picked] - eye, axis=1)
            order = np.argsort(-distance, kind="stable")  # farthest first
            picked, distance = picked[order], distance[order]
            ids = members.batch[picked]
            starts = np.flatnonzero(np.diff(ids, prepend=-1))
            ends = np.append(starts[1:], picked.size)
            for start, end in zip(starts.tolist(), ends.tolist(), strict=True):
                batch = self._by_id[int(ids[start])]
                lists.append(members.rows[picked[start:end]])
                plan.append((batch, base, end - start, float(distance[start])))
                base += end - start
        rows = np.concatenate(lists) if lists else np.zeros(0, dtype=np.int64)
        view.buffer.set(rows, store)
        return plan

    # ---- static groups ---------------------------------------------------------------

    def _settle(self, frame: Frame) -> None:
        """Note who moved since the last frame, ungroup them, group who held still."""
        if self.settle_frames <= 0:
            if self._groups:
                for entity in list(self._group_of):
                    self._ungroup(entity)
                self._rebuild_groups(frame)
            return
        assert self._world is not None
        store = self._world.transforms
        members = self._members
        count = members.count
        if store.tick != self._tick_seen:
            rows = members.rows[:count]
            moved = np.flatnonzero(store.versions[rows] > self._tick_seen)
            members.since[moved] = self._frames
            for index in moved[members.grouped[moved]].tolist():
                self._ungroup(self._entities[index])
            self._tick_seen = store.tick
        settled = members.since[:count] <= self._frames - self.settle_frames
        ready = ~members.grouped[:count] & settled
        candidates = np.flatnonzero(ready)
        if candidates.size:
            self._group(frame, candidates, store)
        if any(group.dirty for group in self._groups.values()):
            self._rebuild_groups(frame)

    def _group(self, frame: Frame, candidates: np.ndarray, store: TransformStore) -> None:
        members = self._members
        mergeable = np.array([self._mergeable(frame, int(b)) for b in members.batch[candidates]])
        rows = members.rows[candidates]
        upright = np.linalg.det(store.instance_data[rows, :3, :3].astype(np.float64)) > 0.0
        picked = candidates[mergeable & upright]
        members.since[candidates[~(mergeable & upright)]] = np.iinfo(np.int64).max // 2
        cells = cell_of(store.instance_data[members.rows[picked], :3, 3], self.static_cell)
        for index, cell in zip(picked.tolist(), map(tuple, cells.tolist()), strict=True):
            key = (int(members.batch[index]), cell)
            group = self._groups.get(key)
            if group is None:
                group = self._groups[key] = Group(key[0], cell)
            entity = self._entities[index]
            group.entities.add(entity)
            group.dirty = True
            self._group_of[entity] = key
            members.grouped[index] = True

    def _ungroup(self, entity: int) -> None:
        key = self._group_of.pop(entity, None)
        index = self._index.get(entity)
        if index is not None:
            self._members.grouped[index] = False
        group = self._groups.get(key) if key is not None else None
        if group is not None:
            group.entities.discard(entity)
            group.dirty = True

    def _mergeable(self, frame: Frame, batch_id: int) -> bool:
        """Whether a batch's members may be merged (its mesh data, cached per batch)."""
        if batch_id not in self._mesh_data:
            batch = self._by_id[batch_id]
            gpu = frame.resources.mesh(batch.mesh)
            plain = gpu.uv1 is None and gpu.skin is None and "@" not in batch.program
            data = None
            if plain and batch.phase is not Phase.TRANSPARENT and not batch.material.mirrored:
                data = frame.resources.build_mesh_data(batch.mesh)
                if data.indices is None or data.primitive != "triangles":
                    data = None
            self._mesh_data[batch_id] = data
        return self._mesh_data[batch_id] is not None

    def _rebuild_groups(self, frame: Frame) -> None:
        """Merge the vertices of every group that changed; drop empty ones."""
        assert self._world is not None
        store = self._world.transforms
        for key, group in list(self._groups.items()):
            if not group.dirty:
                continue
            group.release()
            if not group.entities or key[0] not in self._by_id:
                del self._groups[key]
                continue
            rows = self._members.rows[[self._index[e] for e in group.entities]]
            records = store.instance_data[rows]
            vertices, indices = merged_vertices(self._mesh_data[key[0]], records, records[:, 3])
            group.gpu = upload_group(frame.ctx, vertices, indices, moderngl.TRIANGLES)
            group.centre = np.array(group.gpu.centre, dtype=np.float64)
            group.radius = group.gpu.radius
            group.dirty = False
            self.group_builds += 1
        self._group_revision += 1

    def _groups_in_view(
        self, planes: np.ndarray, eye: np.ndarray, exclude: frozenset[int]
    ) -> tuple[list[Group], np.ndarray]:
        """Groups to draw (culled whole, nearest first) and which grouped members to draw
        as instances instead: those of a group holding an entity this view leaves out."""
        groups = [g for g in self._groups.values() if g.gpu is not None]
        kept = np.zeros(self._members.count, dtype=bool)
        if exclude:
            split = [g for g in groups if not exclude.isdisjoint(g.entities)]
            for group in split:
                kept[[self._index[e] for e in group.entities]] = True
            groups = [g for g in groups if exclude.isdisjoint(g.entities)]
        if not groups:
            return [], kept
        centres = np.array([g.centre for g in groups])
        radii = np.array([g.radius for g in groups])
        shown = spheres_visible(planes, centres, radii) if self.culling else radii >= 0.0
        near = np.linalg.norm(centres - eye, axis=1) - radii
        order = [i for i in np.argsort(near, kind="stable").tolist() if shown[i]]
        return [groups[i] for i in order], kept

    def _draw_group(self, frame: Frame, group: Group) -> DrawCall:
        batch = self._by_id[group.batch_id]
        static = with_defines(batch.program, "STATIC")
        program_name = frame.shading_program(static, sun=self.receives_sun)
        program = frame.resources.program(program_name)
        call = DrawCall(program=program, state=batch.state, depth=0.0)
        call.phase = batch.phase
        apply_frame(program, frame, call)
        apply_frame_lights(program, frame, call)
        for name, value in batch.uniforms.items():
            set_uniform(program, name, value, call)
        apply_material(program, batch.material, frame, into=call)
        assert group.gpu is not None
        call.vao = frame.resources.mesh_vertex_array(group.gpu, program_name)
        frame.counters.instances_drawn += len(group.entities)
        return call

    def _draw(
        self, frame: Frame, view: _View, batch: Batch, base: int, count: int, depth: float
    ) -> DrawCall:
        resources = frame.resources
        program_name = frame.shading_program(batch.program, sun=self.receives_sun)
        program = resources.program(program_name)
        call = DrawCall(program=program, state=batch.state, depth=depth, instances=count)
        call.phase = batch.phase
        call.instance_source = view.buffer
        call.instance_base = base
        apply_frame(program, frame, call)
        apply_frame_lights(program, frame, call)
        for name, value in batch.uniforms.items():
            set_uniform(program, name, value, call)
        apply_material(program, batch.material, frame, into=call)
        call.vao = resources.vertex_array(batch.mesh, program_name)
        return call


def near_reach(projection: np.ndarray) -> float:
    """The distance from the eye to the near plane's corners, from a GL perspective
    matrix (an orthographic one: -1, so nothing is culled by :func:`_outside_split`)."""
    m = np.asarray(projection, dtype=np.float64)
    if abs(m[3, 2]) < 0.5 or abs(m[2, 2] - 1.0) < 1e-12 or 0.0 in (m[0, 0], m[1, 1]):
        return -1.0  # no perspective divide, or not a projection we can read a near from
    near = m[2, 3] / (m[2, 2] - 1.0)
    reach = float(near * np.sqrt(1.0 + 1.0 / m[0, 0] ** 2 + 1.0 / m[1, 1] ** 2))
    return reach if np.isfinite(reach) else -1.0


def _mirrors(store: TransformStore, members: Any, picked: np.ndarray) -> np.ndarray:
    """Whether each picked member's world matrix mirrors (its determinant is below 0)."""
    linear = store.world_rows[members.rows[picked], :, :3].astype(np.float64)
    a, b, c = linear[:, :, 0], linear[:, :, 1], linear[:, :, 2]
    return np.einsum("ij,ij->i", a, np.cross(b, c)) < 0.0


def _outside_split(
    batch: Batch,
    picked: np.ndarray,
    centres: np.ndarray,
    radii: np.ndarray,
    eye: np.ndarray,
    reach: float,
    mirrored: Callable[[np.ndarray], np.ndarray],
) -> list[tuple[np.ndarray, Batch]]:
    """``picked`` cut into members the eye (with the near plane) is outside of, drawn by
    the batch's back-face-culling twin, and the rest, drawn double-sided as asked.

    A member whose world matrix mirrors (a negative scale) turns its winding round, so
    the twin's culling would keep its inside: it stays double-sided."""
    if batch.outside is None or reach < 0.0:
        return [(picked, batch)]
    distance = np.linalg.norm(centres[picked] - eye, axis=1)
    out = distance > radii[picked] * 1.01 + reach
    if out.any():
        out[out] &= ~mirrored(picked[out])
    parts = [(picked[out], batch.outside), (picked[~out], batch)]
    return [(part, drawn_as) for part, drawn_as in parts if part.size]


def _nearest_first(
    picked: np.ndarray, centres: np.ndarray, radii: np.ndarray, eye: np.ndarray
) -> tuple[np.ndarray, float]:
    """``picked`` members sorted by the distance from the eye to their sphere's near side,
    and the smallest such distance (where the batch starts, for ordering batches)."""
    near = np.linalg.norm(centres[picked] - eye, axis=1) - radii[picked]
    order = np.argsort(near, kind="stable")
    return picked[order], float(near[order[0]])


def _marker_types() -> Iterable[type[PassMarker]]:
    """Every PassMarker subclass defined so far (built-in and plugins'), transitively."""
    pending: list[type[PassMarker]] = [PassMarker]
    while pending:
        kind = pending.pop()
        for sub in kind.__subclasses__():
            pending.append(sub)
            yield sub
