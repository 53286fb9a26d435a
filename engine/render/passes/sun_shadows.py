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
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import moderngl
import numpy as np

from engine.components import Material, Mesh, Sun, Transform
from engine.render.frame import Frame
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
from engine.world import World

log = logging.getLogger(__name__)

MAX_CASCADES = 4  # what include/sun.glsl's arrays hold
KERNEL_TEXELS = 1.0  # how far the filter reads from a look-up point (half a texel, bilinear)
SHADOW_PREFIX = "shadow:"  # view names of the cascades' frames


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
    against each cascade's box), for tests and benchmarks; ``caching`` False redraws
    every cascade.
    """

    name = "sun_shadows"
    phase = Phase.OFFSCREEN
    before = ("reflection_probes", "planar_reflection")  # reflections show the shadows
    query = (Sun,)

    def __init__(self) -> None:
        super().__init__()
        self.caching = True
        self.cascades_drawn = 0
        self.caster_draws = 0
        self.instances_drawn = self.instances_culled = 0
        self.atlas: moderngl.Texture | None = None
        self._framebuffer: moderngl.Framebuffer | None = None
        self._layout: tuple[int, int] = (0, 0)  # resolution, cascades of the atlas
        self._keys: list[bytes | None] = []
        self._structure: object = None  # esper's mesh query list: a new one, a new scene
        self._positions = np.zeros((0, 3), dtype=np.float32)  # last frame's, per store row
        self._tick = -1
        self.non_casters = NonCasters()

    def render(self, frame: Frame) -> None:
        self.cascades_drawn = self.caster_draws = 0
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
        dirty = self._dirty_tiles(frame, cascades)
        exclude = self.non_casters.get(frame.world)
        lod = (np.asarray(frame.camera_position, np.float64), self._lod_scale(frame))
        excluded = repr(sorted(exclude)).encode() if exclude else b""
        for index, cascade in enumerate(cascades):
            key = b"".join((cascade.matrix.tobytes(), excluded))
            if self.caching and not dirty[index] and self._keys[index] == key:
                continue
            self._draw_cascade(frame, index, cascade, exclude, lod)
            self._keys[index] = key
        assert self.atlas is not None
        soft = sun.shadow_filter == "soft" or (
            sun.shadow_filter == "auto" and not is_software_renderer(frame.ctx)
        )
        frame.sun_shadows = SunShadowMaps(
            self.atlas, cascades, pack_uniforms(frame, sun, cascades, self.atlas.size), soft
        )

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

    def _dirty_tiles(self, frame: Frame, cascades: list[Cascade]) -> list[bool]:
        """Per cascade: did a caster move in or near it, or did the scene's entities change?"""
        count = len(cascades)
        world = frame.world
        rows = world.query(Transform, Mesh, Material)
        store = sync_transforms(frame)  # the mesh passes' sync of this frame, done first
        positions = store.instance_data[:, :3, 3]
        if rows is not self._structure:  # an entity or component added or removed
            self._structure = rows
            self._positions = positions.copy()
            self._tick = store.tick
            return [True] * count
        if store.tick == self._tick and positions.shape[0] == self._positions.shape[0]:
            return [False] * count
        known = min(positions.shape[0], self._positions.shape[0])
        moved = np.flatnonzero(store.versions[:known] > self._tick)
        grown = np.arange(known, positions.shape[0])
        self._tick = store.tick
        before = self._positions[moved]
        self._positions = positions.copy()
        if moved.size == 0 and grown.size == 0:
            return [False] * count
        points = np.concatenate([before, positions[moved], positions[grown]]).astype(np.float64)
        reach = np.concatenate(
            [store.scale_bound[moved], store.scale_bound[moved], store.scale_bound[grown]]
        ).astype(np.float64)
        return [_touches(cascade, points, reach) for cascade in cascades]

    def _draw_cascade(
        self,
        frame: Frame,
        index: int,
        cascade: Cascade,
        exclude: frozenset[int],
        lod: tuple[np.ndarray, float],
    ) -> None:
        assert self._framebuffer is not None
        resolution, count = self._layout
        columns, _ = atlas_layout(count)
        origin = ((index % columns) * resolution, (index // columns) * resolution)
        framebuffer = self._framebuffer
        framebuffer.use()
        framebuffer.depth_mask = True
        framebuffer.clear(depth=1.0, viewport=(*origin, resolution, resolution))
        eye = cascade.centre - cascade.view[2, :3] * cascade.depth_range  # toward the sun
        child = frame.child(
            f"{SHADOW_PREFIX}sun:{index}", framebuffer, (resolution, resolution),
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
        self.caster_draws += child.counters.draw_calls
        self.instances_drawn += child.counters.instances_drawn
        self.instances_culled += child.counters.instances_culled
        frame.counters.draw_calls += child.counters.draw_calls

    def _release_atlas(self) -> None:
        if self._framebuffer is not None:
            self._framebuffer.release()
            self._framebuffer = None
        if self.atlas is not None:
            self.atlas.release()
            self.atlas = None
        self._layout = (0, 0)
        self._keys = []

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
