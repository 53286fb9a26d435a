"""The one object every system's ``process(ctx)`` receives.

It reads as the scene clock too (``ctx.time``, ``ctx.dt``, ``ctx.paused``), so a system
written for ``process(clock)`` keeps working. What a game needs beyond time:

    class Collect(esper.Processor):
        requires = ("pickup",)          # runs in scenes that have pickups

        def process(self, ctx):
            if ctx.input.was_pressed("jump"):
                ctx.play_sound("sounds/jump.wav")
            player = ctx.entity("player")
            for entity, (t, _) in ctx.world.query(Transform, Pickup):
                ...
                ctx.commands.despawn(entity)
                ctx.events.send(Collected(entity))
            ctx.spawn("crate", transform={"position": [0, 40, 0]})

Commands are applied after the stage; events live until the end of the next frame.
A click in the window is a :class:`Clicked` event naming what is under the pointer.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Hashable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from engine.clock import SceneClock
from engine.components import Camera
from engine.gameplay.commands import Commands, Spawned
from engine.gameplay.events import Events
from engine.gameplay.ground import WorldGround
from engine.input import InputState
from engine.queries import Hit, RayMask, pick, raycast
from engine.world import World

E = TypeVar("E")


@dataclass(frozen=True)
class Clicked:
    """A mouse button went down over the window: what it is over (``hit`` None: sky)."""

    button: str
    x: float
    y: float
    hit: Hit | None


@dataclass
class Services:
    """What the app (a window, or the headless runner) does for systems; each may be
    missing, as in a still, where quitting or switching scenes means nothing."""

    screenshot: Callable[[Path], None] | None = None
    quit: Callable[[], None] | None = None
    load_scene: Callable[[Path], None] | None = None
    play_sound: Callable[..., Any] | None = None
    geometry: Any = None  # what raycasts read heightmaps and models from (the resources)
    view_size: Callable[[], tuple[int, int]] | None = None  # the window's pixels, for pick


@dataclass
class FrameContext:
    """Clock, input, commands, events, camera, ground and the app's services.

    ``dt`` is the step of the stage running: the frame's scene time, or the fixed step
    inside ``fixed_update``. ``system`` is the name of the system being run (events
    keep a reading cursor per system).
    """

    world: World
    clock: SceneClock
    input: InputState
    commands: Commands
    events: Events
    ground: WorldGround | None = None
    services: Services = field(default_factory=Services)
    fixed_timestep: float | None = None
    frame: int = 0
    system: Hashable = None
    _step_dt: float | None = None

    # ---- the clock -------------------------------------------------------------------

    @property
    def time(self) -> float:
        return self.clock.time

    @property
    def dt(self) -> float:
        return self.clock.dt if self._step_dt is None else self._step_dt

    @property
    def paused(self) -> bool:
        return self.clock.paused

    # ---- the world -------------------------------------------------------------------

    @property
    def camera(self) -> Camera | None:
        """The active camera, or None in a scene without one."""
        for _, camera in self.world.query_component(Camera):
            if camera.active:
                return camera
        return None

    def entity(self, name: str) -> int | None:
        """The entity named ``name`` in the scene (or spawned with that name)."""
        return self.world.entity_named(name)

    def spawn(
        self, prefab: str | None = None, *components: Any, name: str | None = None, **tables: Any
    ) -> Spawned:
        """:meth:`Commands.spawn`: a prefab with scene-file overrides, or objects."""
        return self.commands.spawn(prefab, *components, name=name, **tables)

    def despawn(self, entity: int) -> None:
        self.commands.despawn(entity)

    def send(self, event: Any) -> None:
        self.events.send(event)

    def read(self, event_type: type[E]) -> list[E]:
        """Events of ``event_type`` this system has not read yet."""
        return self.events.read(event_type, self.system)

    def raycast(
        self,
        origin: Any,
        direction: Any,
        max_distance: float = math.inf,
        mask: RayMask = RayMask.SOLID,
        exclude: Collection[int] = (),
    ) -> Hit | None:
        """What a ray hits first (:func:`engine.queries.raycast`): terrain, meshes, model
        parts, and water if ``mask`` says so; None if nothing within ``max_distance``."""
        return raycast(
            self.world,
            origin,
            direction,
            max_distance,
            mask,
            geometry=self.services.geometry,
            exclude=exclude,
        )

    def pick(
        self, x: float, y: float, mask: RayMask = RayMask.SOLID, exclude: Collection[int] = ()
    ) -> Hit | None:
        """What the active camera shows at window pixel (x, y) (0, 0 bottom-left, as the
        mouse reports it); None for the sky or where there is no view."""
        if self.services.view_size is None:
            return None
        size = self.services.view_size()
        return pick(self.world, x, y, size, mask, geometry=self.services.geometry, exclude=exclude)

    # ---- the app ---------------------------------------------------------------------

    def screenshot(self, path: str | Path) -> None:
        """Save the frame being made (overlays included) to ``path`` once it is drawn."""
        if self.services.screenshot is not None:
            self.services.screenshot(Path(path))

    def quit(self) -> None:
        """End the game after this frame (a still ignores it)."""
        if self.services.quit is not None:
            self.services.quit()

    def load_scene(self, path: str | Path) -> None:
        """Switch to another scene file between this frame and the next."""
        if self.services.load_scene is not None:
            self.services.load_scene(Path(path))

    def play_sound(
        self,
        source: str,
        volume: float = 1.0,
        loop: bool = False,
        position: Any = None,
    ) -> Any:
        """Play a sound file (an asset path); positional where ``position`` is given.
        Silent, never an error, where there is no audio device."""
        if self.services.play_sound is None:
            return None
        return self.services.play_sound(source, volume=volume, loop=loop, position=position)
