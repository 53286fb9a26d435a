"""The per-frame context every pass receives."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from typing import Any

import moderngl
import numpy as np

from engine.components import Camera, Light, Sun
from engine.errors import TarnError
from engine.render.debug_views import DEBUG_FRAGMENTS, SUN_DEBUG_VIEWS
from engine.render.state import RenderState, StateTracker
from engine.resources.manager import ResourceManager
from engine.world import World


@dataclass
class FrameCounters:
    """What one frame submitted: the numbers F3 shows beside the timings.

    ``batches`` counts instanced batches with at least one instance in view;
    ``instances_culled`` those left out by frustum culling (they cost no GPU work).
    """

    draw_calls: int = 0
    batches: int = 0
    instances_drawn: int = 0
    instances_culled: int = 0

    def reset(self) -> None:
        self.draw_calls = self.batches = self.instances_drawn = self.instances_culled = 0


@dataclass
class Frame:
    """What a pass needs to draw one frame: matrices, camera, time, viewport and target."""

    ctx: moderngl.Context
    resources: ResourceManager
    world: World
    view: np.ndarray
    projection: np.ndarray
    camera_position: np.ndarray
    time: float
    viewport: tuple[int, int]
    target: moderngl.Framebuffer
    lights: list[Light] = field(default_factory=list)  # gathered once, read by every pass
    counters: FrameCounters = field(default_factory=FrameCounters)
    gl_state: StateTracker | None = None
    # Which view of the scene this is: "main" is the player's; passes keep per-view
    # caches (culling, instance lists) by this name. A mirrored view (a planar
    # reflection) turns triangle winding round; ``exclude`` lists entities not drawn
    # (a reflection probe's own object).
    view_name: str = "main"
    mirrored: bool = False
    exclude: frozenset[int] = frozenset()
    draw_view: Callable[..., None] | None = None  # set by the pipeline drawing this frame
    debug_view: str = "lit"  # engine.render.debug_views.DEBUG_VIEWS
    # The scene's sun (None: no sun, and no sun code in any program) and the shadow maps
    # the sun_shadows pass drew for this frame (None: the sun lights without shadows).
    # Other views made by child() share both, so reflections show the same shadows.
    sun: Sun | None = None
    sun_shadows: Any = None  # engine.render.passes.sun_shadows.SunShadowMaps
    # A shadow map's view: mesh passes draw depth only (shading_program) and terrain picks
    # its level of detail as ``lod_view`` (eye, pixel scale) says, the player's view's, so
    # the surface casting a shadow is the one receiving it.
    shadow_caster: bool = False
    lod_view: tuple[np.ndarray, float] | None = None
    viewport_origin: tuple[int, int] = (0, 0)  # where the view sits in its target (an atlas)

    @property
    def aspect(self) -> float:
        return self.viewport[0] / max(1, self.viewport[1])

    def apply_state(self, state: RenderState) -> None:
        """Set depth, blend and cull state for the next draws (the one place that does)."""
        tracker = self.gl_state
        if tracker is None or tracker.framebuffer is not self.target:
            tracker = self.gl_state = StateTracker(self.ctx, self.target, self.mirrored)
        if self.debug_view == "wireframe" and state.depth_test:
            state = state.but(wireframe=True, cull=None)  # scene geometry, not overlays
        tracker.apply(state)

    def shading_program(
        self, material_program: str, chosen: str | None = None, sun: bool = False
    ) -> str:
        """The program to draw a material whose program is ``material_program`` with.

        ``chosen`` is what the pass would pick (a one-light variant, say). In a debug view
        the material's own vertex stage is kept and the view's fragment stage swapped in,
        so every mesh pass shows the view the same way; a shadow map's view swaps in the
        depth-only ``shadow_caster`` stage the same way. ``sun`` says the program knows
        the sun (``include/sun.glsl``): with a sun in the scene it is compiled with
        ``SUN`` (and ``SUN_SHADOWS`` when its maps were drawn for this frame).
        """
        if self.shadow_caster:
            # The material's own vertex stage (skinned@lit: skinned.vert) and its defines.
            program, _, defines = material_program.partition("#")
            vertex = program.split("@", 1)[0]
            return f"{vertex}@{SHADOW_CASTER_FRAGMENT}" + (f"#{defines}" if defines else "")
        fragment = DEBUG_FRAGMENTS.get(self.debug_view)
        if fragment is not None:
            # skinned@lit#MODEL_UV1: keep skinned.vert and the variant's defines.
            program, _, defines = material_program.partition("#")
            vertex = program.split("@", 1)[0]
            name = f"{vertex}@{fragment}" + (f"#{defines}" if defines else "")
            if sun and self.debug_view in SUN_DEBUG_VIEWS and self.sun is not None:
                return with_defines(name, self.sun_defines())
            return name
        name = chosen or material_program
        if sun and self.sun is not None:
            return with_defines(name, self.sun_defines())
        return name

    def sun_defines(self) -> str:
        """The defines of ``include/sun.glsl`` this frame's sun needs."""
        if self.sun_shadows is None:
            return "SUN"
        return "SUN,SUN_SHADOWS,SUN_SOFT_SHADOWS" if self.sun_shadows.soft else "SUN,SUN_SHADOWS"

    def child(
        self,
        view_name: str,
        target: moderngl.Framebuffer,
        viewport: tuple[int, int],
        view: np.ndarray,
        projection: np.ndarray,
        camera_position: Any,
        mirrored: bool = False,
        exclude: Iterable[int] = (),
    ) -> Frame:
        """Another view of the same scene at the same time (a reflection, a probe face).

        It shares the world, resources and lights; it has its own target, matrices,
        counters and GL state, and is drawn with :meth:`render_view`.
        """
        return replace(
            self,
            view=view,
            projection=projection,
            camera_position=np.asarray(camera_position, dtype=np.float32),
            viewport=viewport,
            target=target,
            counters=FrameCounters(),
            gl_state=None,
            view_name=view_name,
            mirrored=mirrored,
            exclude=frozenset(exclude),
        )

    def render_view(self, view: Frame, phases: Iterable[Any]) -> None:
        """Draw ``view`` (made by :meth:`child`) through the pipeline drawing this frame,
        with only the passes and draws of ``phases`` (say opaque and background)."""
        if self.draw_view is None:
            raise TarnError("render_view() needs a frame drawn by a Pipeline")
        self.draw_view(view, frozenset(phases))

    def view_projection(self) -> np.ndarray:
        """``projection @ view``, computed once per frame (culling reads it)."""
        cached = self.__dict__.get("_view_projection")
        if cached is None:
            cached = self.__dict__["_view_projection"] = self.projection.astype(
                np.float64
            ) @ self.view.astype(np.float64)
        return cached


SHADOW_CASTER_FRAGMENT = "shadow_caster"  # shaders/shadow_caster.frag: depth only


def with_defines(program: str, defines: str) -> str:
    """``program`` with more ``#define``s: ``water#WATER_FRESNEL`` + ``SUN`` ->
    ``water#WATER_FRESNEL,SUN`` (see ResourceManager.program)."""
    base, _, existing = program.partition("#")
    return f"{base}#{existing},{defines}" if existing else f"{base}#{defines}"


def scene_sun(world: World) -> Sun | None:
    """The scene's sun: the first Sun entity (a scene has one), or None."""
    for _, sun in world.query_component(Sun):
        return sun
    return None


def active_camera(world: World) -> Camera:
    """The first camera marked active; a scene without one is an error."""
    for _, camera in world.query_component(Camera):
        if camera.active:
            return camera
    raise TarnError("the scene has no active Camera entity")


def build_frame(
    world: World,
    ctx: moderngl.Context,
    resources: ResourceManager,
    target: moderngl.Framebuffer,
    viewport: tuple[int, int],
    time: float,
) -> Frame:
    camera = active_camera(world)
    aspect = viewport[0] / max(1, viewport[1])
    return Frame(
        ctx=ctx,
        resources=resources,
        world=world,
        view=camera.view(),
        projection=camera.projection(aspect),
        camera_position=camera.position.copy(),
        time=time,
        viewport=viewport,
        target=target,
        lights=[light for _, light in world.query_component(Light)],
        sun=scene_sun(world),
    )
