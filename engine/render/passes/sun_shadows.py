"""SunShadowPass: the sun's cascaded shadow maps, drawn into one depth atlas per frame.

Each cascade is the scene's opaque phase drawn again from the sun (``frame.child`` with
an orthographic, texel-snapped view: engine/render/shadow_maths.py) into its own tile
of a depth texture, with every mesh pass's material vertex stage and the depth-only
``shadow_caster`` fragment stage. An atlas, not a texture array: moderngl makes 2D depth
textures only, and one 2D texture with a comparison sampler is what every receiver
binds. Receivers read the maps through ``frame.sun_shadows`` (set here for this frame
only), so with this pass off the sun still lights the scene, without shadows.

A cascade keeps last frame's map when its light matrix is the same (the camera did not
move by a texel, nor turn, and the sun did not change), no entity was added or removed,
the set of non-casters is the same, and no transform that moved was in or near its
tile, before or after the move: a still scene draws no shadow map at all.

Static caster caching (issue 20): a caster whose transform changed in the last
``dynamic_frames`` frames is *dynamic*, every other one *static*. A cascade with no
dynamic caster near it holds only static casters and is read as drawn (no copy). A
cascade that holds dynamic casters keeps its static depth in a second atlas (made the
first time one is needed, the one extra atlas), redrawn only when its matrix or the static
set near it changes; each frame that tile is copied into the atlas receivers read and only
the dynamic casters drawn on top, so one rolling marble does not redraw the terrain.
Depth testing keeps the nearer depth of the two draws, so the map equals one full draw.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

import moderngl
import numpy as np

from engine.components import Material, Mesh, Sun, Transform
from engine.render.frame import Frame
from engine.render.gl_calls import RawGL, load_raw_gl
from engine.render.instancing import sync_transforms
from engine.render.pass_base import Phase, RenderPass
from engine.render.shadow_maths import (
    Cascade,
    atlas_layout,
    cascades_for,
    tile_matrix,
    tile_rect,
)
from engine.render.target import is_software_renderer
from engine.render.terrain_lod import pixel_scale
from engine.transform_store import TransformStore
from engine.world import World

log = logging.getLogger(__name__)

MAX_CASCADES = 4  # what include/sun.glsl's arrays hold
KERNEL_TEXELS = 1.0  # how far the filter reads from a look-up point (half a texel, bilinear)
SHADOW_PREFIX = "shadow:"  # view names of the cascades' frames
Rect = tuple[int, int, int, int]  # x, y, width, height in atlas texels
EMPTY: Rect = (0, 0, 0, 0)
SPHERE_MARGIN = 1.25  # on a mover's bounding sphere: skinning can reach past the bind pose
FOOTPRINT_TEXELS = 3.0  # and texels around it: rasterisation and the filter's reach
DYNAMIC_FRAMES = 30  # frames a caster stays dynamic after it last moved (half a second)


@dataclass
class SunShadowMaps:
    """What receivers need this frame: the atlas and the cascades' uniforms, packed."""

    atlas: moderngl.Texture
    cascades: list[Cascade]
    uniforms: dict[str, bytes]
    soft: bool = False  # four filter taps (SUN_SOFT_SHADOWS), not one


class SunShadowPass(RenderPass):
    """Draw the cascades of the scene's sun that changed; publish them on the frame.

    ``cascades_drawn``, ``caster_draws`` and ``instances_drawn`` / ``instances_culled``
    count what the last frame drew (a still scene: none; instanced batches are culled
    against each cascade's box), for tests and benchmarks; ``static_draws`` /
    ``dynamic_draws`` split ``caster_draws`` by caster set and ``copies`` /
    ``copied_texels`` count static depth copied into the receivers' atlas (only where
    the last movers were drawn, as a rectangle). ``caching`` False redraws every cascade with
    every caster; ``static_caching`` False keeps the older rule (a cascade a caster
    moved in is drawn whole).
    """

    name = "sun_shadows"
    phase = Phase.OFFSCREEN
    before = ("reflection_probes", "planar_reflection")  # reflections show the shadows
    query = (Sun,)

    def __init__(self) -> None:
        super().__init__()
        self.caching = True
        self.static_caching = True
        self.dynamic_frames = DYNAMIC_FRAMES
        self.cascades_drawn = 0
        self.caster_draws = self.static_draws = self.dynamic_draws = self.copies = 0
        self.copied_texels = 0
        self.instances_drawn = self.instances_culled = 0
        self.atlas: moderngl.Texture | None = None
        self._framebuffer: moderngl.Framebuffer | None = None
        # The static casters' depth of cascades that hold dynamic ones; made when needed.
        self.static_atlas: moderngl.Texture | None = None
        self._static_framebuffer: moderngl.Framebuffer | None = None
        self._raw: RawGL | None = None
        self._raw_loaded = False
        self._layout: tuple[int, int] = (0, 0)  # resolution, cascades of the atlas
        # Per cascade, the key (matrix, non-casters) of static-only depth in each atlas's
        # tile, or None: the receivers' tile also holds dynamic casters, or is stale.
        self._keys: list[bytes | None] = []
        self._static_keys: list[bytes | None] = []
        # Per cascade, where the receivers' tile may differ from the static one (the last
        # movers' footprint); None: anywhere.
        self._overdrawn: list[Rect | None] = []
        self._seen_keys: list[bytes | None] = []  # each cascade's key last frame
        self._row_mesh: dict[int, Mesh] = {}
        self._spheres: dict[int, tuple[float, float, float, float] | None] = {}
        self._scale_bounds: np.ndarray = np.zeros(0, dtype=np.float32)  # per row, this frame
        self._structure: object = None  # esper's mesh query list: a new one, a new scene
        self._matrices = np.zeros((0, 3, 4), dtype=np.float32)  # last frame's, per store row
        self._tick = -1
        self.non_casters = NonCasters()
        self._frame_index = 0
        self._moved_at = np.zeros(0, dtype=np.int64)  # per store row: the frame it last moved
        self._row_entity = np.zeros(0, dtype=np.int64)  # per store row: its caster, or -1
        self._dynamic_rows = np.zeros(0, dtype=np.int64)
        self._casters: frozenset[int] = frozenset()  # every mesh entity

    def render(self, frame: Frame) -> None:
        self.cascades_drawn = self.caster_draws = 0
        self.static_draws = self.dynamic_draws = self.copies = self.copied_texels = 0
        self.instances_drawn = self.instances_culled = 0
        sun = frame.sun
        if sun is None and self.atlas is not None:
            self._release_atlas()  # the sun is gone: so is its memory
        if sun is None or not sun.shadows or frame.shadow_caster:
            return
        resolution, count = int(sun.shadow_resolution), int(sun.cascades)
        cascades = cascades_for(
            frame.view, frame.projection, np.asarray(sun.direction), count,
            float(sun.shadow_distance), float(sun.split_lambda), resolution,
            float(sun.shadow_distance),
        )  # fmt: skip
        self._ensure_atlas(frame.ctx, resolution, count)
        if not self._raw_loaded:
            self._raw, self._raw_loaded = load_raw_gl(frame.ctx), True
        dirty, holds = self._dirty_tiles(frame, cascades)
        exclude = self.non_casters.get(frame.world)
        lod = (np.asarray(frame.camera_position, np.float64), self._lod_scale(frame))
        sets = self._caster_sets(exclude)
        for index, cascade in enumerate(cascades):
            key = b"".join((cascade.matrix.tobytes(), repr(sorted(exclude)).encode()))
            if dirty[index]:
                self._keys[index] = self._static_keys[index] = None
            self._update_cascade(frame, index, cascade, key, holds[index], sets, lod)
        assert self.atlas is not None
        soft = sun.shadow_filter == "soft" or (
            sun.shadow_filter == "auto" and not is_software_renderer(frame.ctx)
        )
        frame.sun_shadows = SunShadowMaps(
            self.atlas, cascades, pack_uniforms(frame, sun, cascades, self.atlas.size), soft
        )

    def _caster_sets(self, exclude: frozenset[int]) -> tuple[frozenset[int], ...]:
        """What each kind of draw leaves out: (every caster's, the static's, the dynamic's)."""
        dynamic = self._row_entity[self._dynamic_rows]
        dynamic_set = frozenset(int(e) for e in dynamic[dynamic >= 0])
        return exclude, exclude | dynamic_set, exclude | (self._casters - dynamic_set)

    def _update_cascade(
        self,
        frame: Frame,
        index: int,
        cascade: Cascade,
        key: bytes,
        holds_dynamic: bool,
        sets: tuple[frozenset[int], ...],
        lod: tuple[np.ndarray, float],
    ) -> None:
        """Bring one cascade's tile of the receivers' atlas up to date, drawing least."""
        every, static_only, dynamic_only = sets
        footprint: Rect | None = EMPTY
        if holds_dynamic and self.caching and self._raw is not None:
            footprint = self._footprint(frame, index, cascade)
            holds_dynamic = footprint != EMPTY  # near the tile, but every mover is off it
        moved_map = key != self._seen_keys[index]  # the camera or the sun moved it
        self._seen_keys[index] = key
        if not self.caching or (holds_dynamic and self._raw is None):
            # Every caster at once: asked for, or no way to copy a static tile here.
            self._draw_cascade(frame, index, cascade, every, lod, "caster_draws")
            self._keys[index] = self._static_keys[index] = None
            return
        if not holds_dynamic:
            if self._keys[index] == key:
                return  # static depth in place: read as it is
            if self._static_keys[index] == key:
                self._restore(index)  # the movers left this cascade: put static depth back
            else:
                self._draw_cascade(frame, index, cascade, static_only, lod, "static_draws")
                self._overdrawn[index] = None
            self._keys[index] = key
            return
        if self._static_keys[index] != key and self._keys[index] != key and moved_map:
            # A map that moves this frame (a camera following the player) would be
            # drawn twice, static then movers: draw it once, whole, as before caching.
            self._draw_cascade(frame, index, cascade, every, lod, "caster_draws")
            self._keys[index] = self._static_keys[index] = self._overdrawn[index] = None
            return
        if self._static_keys[index] != key:
            self._ensure_static_atlas(frame.ctx)
            if self._keys[index] == key:
                self._copy_tile(index, to_receivers=False)  # it was static until now
                self._overdrawn[index] = EMPTY
            else:
                target = self._static_framebuffer
                self._draw_cascade(frame, index, cascade, static_only, lod, "static_draws", target)
                self._overdrawn[index] = None  # the receivers' tile is stale everywhere
            self._static_keys[index] = key
        self._restore(index)
        self._draw_cascade(
            frame, index, cascade, dynamic_only, lod, "dynamic_draws", clear=False,
            view_suffix=":dynamic",
        )  # fmt: skip
        self._overdrawn[index] = footprint
        self._keys[index] = None

    def _restore(self, index: int) -> None:
        """Make the receivers' tile static-only again, copying only where movers were."""
        rect = self._overdrawn[index]
        if rect is None:
            rect = self._tile_rect(index)
        if rect[2] > 0 and rect[3] > 0:
            self._copy_rect(rect, to_receivers=True)
        self._overdrawn[index] = EMPTY

    def _footprint(self, frame: Frame, index: int, cascade: Cascade) -> Rect | None:
        """The texels of cascade ``index``'s tile the dynamic casters can have written:
        their bounding spheres seen from the sun, with a margin; None where a caster's
        bound is unknown (the whole tile is copied back then)."""
        rows = self._dynamic_rows
        if rows.size == 0:
            return EMPTY
        spheres = [self._local_sphere(frame, int(row)) for row in rows]
        if any(sphere is None for sphere in spheres):
            return None
        local = np.array(spheres, dtype=np.float64)  # (n, 4): centre, radius
        matrices = self._matrices[rows].astype(np.float64)  # this frame's, (n, 3, 4)
        centres = np.einsum("nij,nj->ni", matrices[:, :, :3], local[:, :3]) + matrices[:, :, 3]
        radii = local[:, 3] * self._scale_bounds[rows] * SPHERE_MARGIN
        clip = cascade.matrix[:2, :3] @ centres.T + cascade.matrix[:2, 3:4]  # (2, n), ortho
        resolution = self._layout[0]
        x0, y0, _, _ = self._tile_rect(index)
        texels = (clip * 0.5 + 0.5) * resolution
        reach = radii * abs(cascade.matrix[0, :3]).max() * 0.5 * resolution + FOOTPRINT_TEXELS
        low = np.floor((texels - reach).min(axis=1)).clip(0, resolution).astype(int)
        high = np.ceil((texels + reach).max(axis=1)).clip(0, resolution).astype(int)
        if (high <= low).any():
            return EMPTY  # every mover is off this tile
        return (x0 + int(low[0]), y0 + int(low[1]), int(high[0] - low[0]), int(high[1] - low[1]))

    def _local_sphere(self, frame: Frame, row: int) -> tuple[float, float, float, float] | None:
        """A caster's bounding sphere in its mesh's own space, looked up once per row."""
        if row in self._spheres:
            return self._spheres[row]
        mesh = self._row_mesh.get(row)
        sphere = None
        if mesh is not None and mesh.kind != "heightmap":
            try:
                gpu = frame.resources.mesh(mesh)
                x, y, z = gpu.centre
                sphere = (float(x), float(y), float(z), float(gpu.radius))
            except Exception:  # noqa: BLE001 - an unknown bound costs a whole-tile copy only
                log.debug("no bound for the mesh of transform row %d", row, exc_info=True)
        self._spheres[row] = sphere
        return sphere

    def _tile_rect(self, index: int) -> tuple[int, int, int, int]:
        resolution, count = self._layout
        columns, _ = atlas_layout(count)
        return ((index % columns) * resolution, (index // columns) * resolution,
                resolution, resolution)  # fmt: skip

    def _copy_tile(self, index: int, to_receivers: bool) -> None:
        """Copy one cascade's depth between the static atlas and the receivers' one."""
        self._copy_rect(self._tile_rect(index), to_receivers)

    def _copy_rect(self, rect: Rect, to_receivers: bool) -> None:
        """Copy a region's depth between the static atlas and the receivers' one."""
        assert self._raw is not None and self._framebuffer is not None
        assert self._static_framebuffer is not None
        source, destination = self._static_framebuffer, self._framebuffer
        if not to_receivers:
            source, destination = destination, source
        self._raw.blit_depth_region(source, destination, rect)
        self.copies += 1
        self.copied_texels += rect[2] * rect[3]

    def _ensure_static_atlas(self, ctx: moderngl.Context) -> None:
        """The static casters' atlas, the size of the receivers' (never sampled)."""
        if self.static_atlas is not None:
            return
        assert self.atlas is not None
        self.static_atlas = ctx.depth_texture(self.atlas.size)
        self._static_framebuffer = ctx.framebuffer(depth_attachment=self.static_atlas)

    @staticmethod
    def _lod_scale(frame: Frame) -> float:
        return pixel_scale(frame.projection, frame.viewport[1])

    def _ensure_atlas(self, ctx: moderngl.Context, resolution: int, count: int) -> None:
        """The depth atlas for ``count`` tiles of ``resolution``, remade when that changes."""
        if self.atlas is not None and self._layout == (resolution, count):
            return
        self._release_atlas()
        columns, rows = atlas_layout(count)
        self.atlas = ctx.depth_texture((columns * resolution, rows * resolution))
        # A comparison sampler ("<=": lit where the surface is no farther than the map
        # says), filtered bilinearly: four texels compared and blended per fetch.
        self.atlas.compare_func = "<="
        self.atlas.filter = (moderngl.LINEAR, moderngl.LINEAR)
        self.atlas.repeat_x = self.atlas.repeat_y = False
        self._framebuffer = ctx.framebuffer(depth_attachment=self.atlas)
        self._layout = (resolution, count)
        self._keys = [None] * count
        self._static_keys = [None] * count
        self._overdrawn = [None] * count
        self._seen_keys = [None] * count

    def _dirty_tiles(self, frame: Frame, cascades: list[Cascade]) -> tuple[list[bool], list[bool]]:
        """Per cascade: must its static depth be drawn again, and does it hold a dynamic
        caster? Static depth goes stale when the scene's entities change or when a caster
        near the cascade turns dynamic or static (with the older rule: when one moves)."""
        count = len(cascades)
        world = frame.world
        rows = world.query(Transform, Mesh, Material)
        store = sync_transforms(frame)  # the mesh passes' sync of this frame, done first
        matrices = store.world_rows
        positions = matrices[:, :, 3]
        self._frame_index += 1
        if rows is not self._structure:  # an entity or component added or removed
            self._structure = rows
            self._matrices = matrices.copy()
            self._tick = store.tick
            self._map_rows(rows, store)
            self._dynamic_rows = np.zeros(0, dtype=np.int64)
            return [True] * count, [False] * count
        before = self._matrices[:, :, 3]
        moved = grown = np.zeros(0, dtype=np.int64)
        if store.tick != self._tick or matrices.shape[0] != self._matrices.shape[0]:
            known = min(matrices.shape[0], self._matrices.shape[0])
            stamped = np.flatnonzero(store.versions[:known] > self._tick)
            # A stamp is any change (an instance colour too); only a new matrix moves a shadow.
            differs = (matrices[stamped] != self._matrices[stamped]).reshape(stamped.size, -1)
            moved = stamped[differs.any(axis=1)]
            grown = np.arange(known, matrices.shape[0])
            self._matrices = matrices.copy()
        self._tick = store.tick
        self._scale_bounds = store.scale_bound
        if not self.static_caching:
            changed = moved
            dynamic = np.zeros(0, dtype=np.int64)
        else:
            changed, dynamic = self._classify(moved, store.capacity)
        points = np.concatenate([before[changed], positions[changed], positions[grown]])
        reach = store.scale_bound[np.concatenate([changed, changed, grown])]
        dirty = [False] * count
        if points.shape[0]:
            dirty = [_touches(c, points.astype(np.float64), reach.astype(np.float64))
                     for c in cascades]  # fmt: skip
        holds = [False] * count
        if dynamic.size:
            spots = positions[dynamic].astype(np.float64)
            bounds = store.scale_bound[dynamic].astype(np.float64)
            holds = [_touches(c, spots, bounds) for c in cascades]
        return dirty, holds

    def _map_rows(self, rows: list[tuple[int, Any]], store: TransformStore) -> None:
        """Which caster each transform row belongs to, for a new set of entities."""
        capacity = store.capacity
        self._row_entity = np.full(capacity, -1, dtype=np.int64)
        self._moved_at = np.full(capacity, -(10**9), dtype=np.int64)
        self._row_mesh, self._spheres = {}, {}
        for entity, (transform, mesh, _) in rows:
            row = store.row_of(transform)
            if row is not None:
                self._row_entity[row] = entity
                self._row_mesh[row] = mesh
        self._casters = frozenset(int(e) for e in self._row_entity[self._row_entity >= 0])

    def _classify(self, moved: np.ndarray, capacity: int) -> tuple[np.ndarray, np.ndarray]:
        """Rows that turned dynamic or static this frame, and the dynamic casters' rows."""
        if self._moved_at.shape[0] < capacity:  # rows added with no new entity
            grow = capacity - self._moved_at.shape[0]
            self._moved_at = np.concatenate([self._moved_at, np.full(grow, -(10**9))])
            self._row_entity = np.concatenate([self._row_entity, np.full(grow, -1)])
        moved = moved[self._row_entity[moved] >= 0]  # casters only: a camera casts nothing
        self._moved_at[moved] = self._frame_index
        recent = self._frame_index - self._moved_at < self.dynamic_frames
        dynamic = np.flatnonzero(recent & (self._row_entity >= 0))
        changed = np.setxor1d(dynamic, self._dynamic_rows, assume_unique=True)
        self._dynamic_rows = dynamic
        return changed.astype(np.int64), dynamic

    def _draw_cascade(
        self,
        frame: Frame,
        index: int,
        cascade: Cascade,
        exclude: frozenset[int],
        lod: tuple[np.ndarray, float],
        counter: str,
        framebuffer: moderngl.Framebuffer | None = None,
        clear: bool = True,
        view_suffix: str = "",
    ) -> None:
        """Draw the casters not in ``exclude`` into cascade ``index``'s tile of
        ``framebuffer`` (the receivers' atlas unless given), counted under ``counter``."""
        framebuffer = framebuffer or self._framebuffer
        assert framebuffer is not None
        resolution = self._layout[0]
        x, y, _, _ = self._tile_rect(index)
        origin = (x, y)
        framebuffer.use()
        framebuffer.depth_mask = True
        if clear:
            framebuffer.clear(depth=1.0, viewport=(*origin, resolution, resolution))
        eye = cascade.centre - cascade.view[2, :3] * cascade.depth_range  # toward the sun
        # Its own view name: an instanced pass keeps one plan per view, and the dynamic
        # draw's would otherwise replace the static one's each frame.
        child = frame.child(
            f"{SHADOW_PREFIX}sun:{index}{view_suffix}", framebuffer, (resolution, resolution),
            cascade.view.astype(np.float32), cascade.projection.astype(np.float32), eye,
            exclude=exclude,
        )  # fmt: skip
        child.shadow_caster = True
        child.lod_view = lod
        child.viewport_origin = origin
        child.debug_view = "lit"
        child.sun_shadows = None
        frame.render_view(child, (Phase.OPAQUE,))
        self.cascades_drawn += 1
        draws = child.counters.draw_calls
        self.caster_draws += draws
        if counter != "caster_draws":
            setattr(self, counter, getattr(self, counter) + draws)
        self.instances_drawn += child.counters.instances_drawn
        self.instances_culled += child.counters.instances_culled
        frame.counters.draw_calls += child.counters.draw_calls

    def _release_atlas(self) -> None:
        if self._static_framebuffer is not None:
            self._static_framebuffer.release()
            self._static_framebuffer = None
        if self.static_atlas is not None:
            self.static_atlas.release()
            self.static_atlas = None
        if self._framebuffer is not None:
            self._framebuffer.release()
            self._framebuffer = None
        if self.atlas is not None:
            self.atlas.release()
            self.atlas = None
        self._layout = (0, 0)
        self._keys = []
        self._static_keys = []
        self._overdrawn = []
        self._seen_keys = []

    def release(self) -> None:
        self._release_atlas()
        self._structure = None
        self.non_casters.forget()
        super().release()


class NonCasters:
    """Entities whose material says ``cast_shadows = false``: left out of every map.

    Kept between frames, because walking every material each frame was the pass's whole
    Python cost in a still scene (10,000 cubes: 1-20 ms, swinging with how busy
    llvmpipe's rasteriser threads kept the shared cores). The set is rebuilt only when
    esper's material list is a new object (an entity or component came or went); a
    material assigned to (:class:`~engine.components.Watched`) is looked at alone.
    ``walks`` counts materials looked at, for tests.
    """

    def __init__(self) -> None:
        self.walks = 0
        self._world: World | None = None
        self._seen: object = None
        self._owners: dict[int, list[int]] = {}  # id(material) -> its entities
        self._materials: dict[int, Material] = {}
        self._changes: dict[int, Material] = {}
        self._set: frozenset[int] = frozenset()

    def get(self, world: World) -> frozenset[int]:
        listed = world.component_list(Material)
        if world is not self._world or listed is not self._seen:
            self._rebuild(world, listed)
        elif self._changes:
            self._refresh()
        return self._set

    def _rebuild(self, world: World, listed: list[tuple[int, Material]]) -> None:
        self.forget()
        self._world, self._seen = world, listed
        for entity, material in listed:
            key = id(material)
            if key not in self._materials:
                self._materials[key] = material
                material.__dict__.setdefault("_watchers", []).append(self._changes)
            self._owners.setdefault(key, []).append(entity)
        self.walks += len(listed)
        off = [key for key, material in self._materials.items() if not material.cast_shadows]
        self._set = frozenset(e for key in off for e in self._owners[key])

    def _refresh(self) -> None:
        changed = set(self._set)
        for key, material in self._changes.items():
            self.walks += 1
            owners = self._owners.get(key, ())
            if material.cast_shadows:
                changed.difference_update(owners)
            else:
                changed.update(owners)
        self._changes.clear()
        self._set = frozenset(changed)

    def forget(self) -> None:
        """Stop hearing about the materials (a new scene, or the pass released)."""
        for material in self._materials.values():
            watchers = material.__dict__.get("_watchers", [])
            if self._changes in watchers:
                watchers.remove(self._changes)
        self._materials.clear()
        self._owners.clear()
        self._changes.clear()
        self._world = self._seen = None
        self._set = frozenset()


def _touches(cascade: Cascade, points: np.ndarray, reach: np.ndarray) -> bool:
    """Whether any point (a moved transform's origin, before or after) lies in or near the
    cascade's tile, seen from the sun. Near: within a quarter of the cascade's radius
    plus four times the transform's largest scale, for the mesh around the origin."""
    light = points @ cascade.view[:2, :3].T
    centre = cascade.view[:2, :3] @ cascade.centre
    margin = cascade.radius * 1.25 + 4.0 * reach
    return bool(np.any(np.all(np.abs(light - centre) <= margin[:, None], axis=1)))


def pack_uniforms(
    frame: Frame, sun: Sun, cascades: list[Cascade], atlas_size: tuple[int, int]
) -> dict[str, bytes]:
    """The cascades' uniforms of ``include/sun.glsl``, as bytes, once per frame."""
    count = len(cascades)
    resolution = int(sun.shadow_resolution)
    scales = np.ones((MAX_CASCADES, 4))
    offsets = np.zeros((MAX_CASCADES, 4))
    cascade_rows = np.zeros((MAX_CASCADES, 4))
    cascade_rows[:, 2] = 1e30  # splits past the last cascade: never reached
    rects = np.zeros((MAX_CASCADES, 4))
    for index, cascade in enumerate(cascades):
        to_tile = tile_matrix(index, count) @ cascade.projection  # diagonal, then offset
        scales[index, :3] = np.diag(to_tile)[:3]
        offsets[index, :3] = to_tile[:3, 3]
        cascade_rows[index] = (cascade.texel, 1.0 / cascade.depth_range, cascade.far, 0.0)
        rects[index] = tile_rect(index, count, resolution, KERNEL_TEXELS)
    params = (count, float(sun.cascade_blend), 1.0 / atlas_size[0], 1.0 / atlas_size[1])
    bias = (float(sun.depth_bias), float(sun.slope_bias), float(sun.normal_bias))

    def f4(values: object) -> bytes:
        return np.ascontiguousarray(values, dtype=np.float32).tobytes()

    return {
        "u_shadow_light": f4(cascades[0].view[:3, :3].T),  # column-major
        "u_shadow_scale": f4(scales),
        "u_shadow_offset": f4(offsets),
        "u_shadow_cascade": f4(cascade_rows),
        "u_shadow_rect": f4(rects),
        "u_shadow_view_z": f4(np.asarray(frame.view, dtype=np.float64)[2]),
        "u_shadow_params": f4(params),
        "u_shadow_bias": f4(bias),
    }
