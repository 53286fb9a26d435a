"""One scene running on one GL context: what a window, ``render``, tools and tests share.

A :class:`Session` owns the world's game side (the clock, the input state, commands,
events, the frame context, the system runner) from the start, and its GL side (the
resources, the renderer and its pipeline, the sound, the installed systems) from
:meth:`Session.open` to :meth:`Session.close`. The window app (:mod:`engine.app`) adds a
window, controls, overlays and a frame loop around one; a still opens one on a headless
context, updates it once at ``--time`` and draws a frame. So a pipeline is assembled and
systems are installed in one place, and a game behaves the same in each.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import esper
import moderngl
import numpy as np

from engine.audio import Audio, SoundSystem
from engine.camera_controller import WALK, FlyCameraController, set_mode
from engine.clock import SceneClock
from engine.components import Camera, FlyCamera, Follow
from engine.errors import TarnError
from engine.gameplay.commands import Commands
from engine.gameplay.context import Clicked, FrameContext, Services
from engine.gameplay.events import Events
from engine.gameplay.ground import WorldGround
from engine.gameplay.runner import Contain, SystemRunner
from engine.gameplay.stages import band_priority
from engine.input import InputState
from engine.input_map import InputMap, plugin_bindings
from engine.plugins import Plugins, discover_plugins
from engine.render.debug_views import check_view
from engine.render.frame import active_camera
from engine.render.pipeline import Pipeline
from engine.renderer import Renderer
from engine.resources.finder import AssetFinder
from engine.resources.manager import ResourceManager
from engine.resources.usage import ResourceKeys, keys_in_use, keys_of
from engine.scene import Scene
from engine.scene.assets import load_named_assets
from engine.scene.loader import SceneLoader
from engine.systems import LAST, engine_system_classes, install_scene_systems
from engine.world import World

log = logging.getLogger(__name__)


def setup_or_release(pipeline: Pipeline, ctx: moderngl.Context, resources: ResourceManager) -> None:
    """Set ``pipeline`` up; if any pass fails, it releases what was made (PipelineError)."""
    pipeline.setup(ctx, resources)


def _run_plain(label: str, work: Callable[[], None]) -> None:
    work()


class Session:
    """A world, its scene and plugins, and (while open) what draws and updates it."""

    def __init__(
        self,
        world: World,
        plugins: Plugins | None = None,
        scene: Scene | None = None,
        loader: SceneLoader | None = None,
    ) -> None:
        self.world = world
        self.plugins = plugins
        self.scene = scene
        self.loader = loader
        self.input = InputState(bindings=self._bindings())
        self.clock = SceneClock()
        self.events = Events()
        self.commands = Commands(world, self._build_entity, self._despawned)
        self.runner = SystemRunner(world)
        self.context = FrameContext(world, self.clock, self.input, self.commands, self.events)
        self.context.fixed_timestep = scene.fixed_timestep if scene is not None else None
        self.frames = 0
        self._resources: ResourceManager | None = None
        self._renderer: Renderer | None = None
        self._audio: Audio | None = None
        self._processors: list[esper.Processor] = []

    # ---- the GL side -------------------------------------------------------------------

    @property
    def services(self) -> Services:
        return self.context.services

    @property
    def resources(self) -> ResourceManager:
        if self._resources is None:
            raise TarnError("the session is not open")
        return self._resources

    @property
    def renderer(self) -> Renderer:
        if self._renderer is None:
            raise TarnError("the session is not open")
        return self._renderer

    @property
    def pipeline(self) -> Pipeline:
        return self.renderer.pipeline

    @property
    def debug_view(self) -> str:
        """How frames are shaded: ``lit`` (the game), or a debug view (F4 cycles them)."""
        return self.renderer.debug_view

    @debug_view.setter
    def debug_view(self, view: str) -> None:
        self.renderer.debug_view = check_view(view)

    @property
    def is_open(self) -> bool:
        return self._resources is not None

    def open(
        self,
        ctx: moderngl.Context,
        finder: AssetFinder,
        shader_roots: Sequence[str | Path],
        pipeline: Pipeline,
        audio: Audio | None = None,
        fly_camera: bool = True,
        prepare: Callable[[ResourceManager], None] | None = None,
    ) -> None:
        """Make the resources and the renderer on ``ctx`` and install the systems.

        ``audio`` (None: silence) plays the scene's sounds and ``ctx.play_sound``;
        ``fly_camera`` installs the fly and walk camera controller (a window's);
        ``prepare`` loads what must load before the passes are set up (a scene's
        resources, so a broken asset or shader is named as itself). If anything fails,
        what was made is released and the error goes on.
        """
        if self.plugins is None:
            self.plugins = discover_plugins()
        try:
            roots = self.plugins.with_shader_roots([Path(r) for r in shader_roots])
            self._resources = ResourceManager(ctx, finder, roots)
            if prepare is not None:
                prepare(self._resources)
            self._renderer = Renderer(ctx, self._resources, pipeline)
            self._audio = audio
            self.services.play_sound = audio.play if audio is not None else None
            self.services.geometry = self._resources
            self.install_systems(fly_camera)
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        """Uninstall the systems and release every GL object and player; safe twice."""
        for processor in self._processors:
            self.world.remove_processor(type(processor))
        self._processors.clear()
        if self._audio is not None:
            self._audio.close()  # every player and source it made
            self._audio = None
        self.services.play_sound = None
        self.services.geometry = None
        if self._renderer is not None:
            self._renderer.release()
            self._renderer = None
        if self._resources is not None:
            log.debug("GPU resources at close: %s", _stats_text(self._resources.stats()))
            self._resources.close()
            log.debug("GPU resources after release: %s", _stats_text(self._resources.stats()))
            self._resources = None

    def replace_pipeline(self, pipeline: Pipeline, set_up: bool = False) -> None:
        """Swap in another pipeline between frames (a reloaded scene's new pass order).

        The new one is set up on the session's context first (unless ``set_up`` says the
        caller did); if that fails it is released and the old one keeps drawing. Passes
        both share keep their on/off state and GPU timing stays as it was; the old one is
        then released.
        """
        old = self.renderer.pipeline
        if not set_up:
            setup_or_release(pipeline, self.resources.ctx, self.resources)
        pipeline.measure_gpu = old.measure_gpu
        enabled = {p.name: p.enabled for p in old.passes}
        for render_pass in pipeline.passes:
            render_pass.enabled = enabled.get(render_pass.name, render_pass.enabled)
        self.renderer.pipeline = pipeline
        old.release()

    # ---- systems -----------------------------------------------------------------------

    def install_systems(self, fly_camera: bool = True) -> None:
        """The camera controller first (input stage: the view is final before anything
        reads it), then the engine's and every installed system in its stage and order;
        the runner decides each frame which of them this scene runs."""
        assert self.plugins is not None
        self.world.activate()
        if fly_camera and esper.get_processor(FlyCameraController) is None:
            # Heights through whichever manager is open now: the camera keeps off the ground.
            controller = FlyCameraController(self.input, self._heightmap)
            self.world.add_processor(controller, priority=band_priority("input", 0))
            self._processors.append(controller)
        installed = install_scene_systems(self.world, lambda: self.resources, self.plugins.systems)
        self._processors += [processor for _name, processor in installed]
        if self._audio is not None and esper.get_processor(SoundSystem) is None:
            sounds = SoundSystem(self.world, self._audio)
            self.world.add_processor(sounds, priority=band_priority("before_render", LAST + 1))
            self._processors.append(sounds)
        self.runner = SystemRunner(
            self.world,
            names={cls: name for name, cls in self.plugins.systems.items()},
            listed=(self.scene.systems or ()) if self.scene is not None else (),
            engine_owned=(*engine_system_classes(), SoundSystem),
            schema=self.plugins.schema,
        )
        self.input.rebind(self._bindings())  # now that the installed systems are known
        self.context.ground = WorldGround(self.world, self._heightmap)
        if fly_camera:
            self.give_camera_its_controller()

    def give_camera_its_controller(self) -> None:
        """The active camera gets the fly (or walk) controller its scene asks for, unless
        it says ``controller = "none"`` or a follow rig drives it."""
        camera = active_camera(self.world)
        for entity, cam in self.world.query_component(Camera):
            if cam is not camera or cam.controller == "none":
                continue
            if self.world.try_component(entity, Follow) is not None:
                continue
            fly = self.world.try_component(entity, FlyCamera)
            if fly is None:
                fly = FlyCamera()
                self.world.add_component(entity, fly)
            if cam.controller == "walk" and fly.mode != WALK:
                set_mode(fly, WALK)

    def update(self, dt: float, contain: Contain = _run_plain) -> None:
        """One frame's update: input edges and scene time advance by ``dt``, clicks become
        events, every system of the scene runs stage by stage (each through ``contain``),
        then the frame's motion and edges are dropped."""
        self.input.begin_frame(dt)
        self.clock.advance(dt)
        self.context.frame = self.frames
        if self.context.ground is not None:
            self.context.ground.refresh()
        self._send_clicks()
        self.runner.run(self.context, contain)
        self.events.next_frame()
        self.input.end_frame()
        self.frames += 1

    def draw(self, framebuffer: moderngl.Framebuffer, size: tuple[int, int]) -> None:
        self.renderer.draw(self.world, framebuffer, size, self.clock.time)

    def set_scene(self, scene: Scene) -> None:
        """The scene now running (a reload's): its bindings, systems and fixed step."""
        self.scene = scene
        self.input.rebind(self._bindings())
        self.runner.reset(scene.systems or ())
        self.context.fixed_timestep = scene.fixed_timestep

    # ---- what the context's commands and clicks need -----------------------------------

    def _send_clicks(self) -> None:
        """A click this frame becomes a :class:`Clicked` event with what is under it (a
        pointer game's clicks; with mouse-look the pointer is the view's centre)."""
        for name in self.input.keys_pressed:
            if not name.startswith("mouse:"):
                continue
            x, y = self.input.mouse_x, self.input.mouse_y
            if self.input.captured and self.services.view_size is not None:
                width, height = self.services.view_size()
                x, y = width / 2.0, height / 2.0
            hit = self.context.pick(x, y)
            self.events.send(Clicked(name.removeprefix("mouse:"), x, y, hit))

    def _bindings(self) -> InputMap:
        """Defaults, then what installed systems bind, then the scene's ``[input]``."""
        systems = self.plugins.systems.values() if self.plugins is not None else ()
        base = plugin_bindings(systems)
        return self.scene.bindings(base) if self.scene is not None else base

    def _build_entity(self, prefab: str | None, name: str, tables: Any) -> list[Any]:
        """A spawned entity's components, checked as the scene file's would be."""
        if self.scene is None:
            raise TarnError("spawning from a prefab needs the scene the game plays")
        loader = self.loader or SceneLoader(schema=self.scene.schema)
        table = {"name": name, **({"prefab": prefab} if prefab is not None else {}), **tables}
        definition = loader.entity(self.scene, table)
        if self._resources is not None:
            # What it names loads now, inside the system that spawns it: a file that does
            # not load is that system's error (a banner line), never a frame's.
            alone = Scene(
                name=self.scene.name,
                entities=[definition],
                path=self.scene.path,
                schema=self.scene.schema,
            )
            load_named_assets(alone, self._resources)
        return definition.build(self.scene.schema)

    def _despawned(self, entities: list[int], delete: Callable[[], None]) -> None:
        """Delete despawned entities; release what they used and nothing else does."""
        used = keys_of([c for e in entities for c in self.world.components_for_entity(e)])
        delete()
        if self._resources is None or not used:
            return
        listed = ResourceKeys.listed(self.scene.resources) if self.scene else ResourceKeys()
        self._resources.sweep(keys_in_use(self.world) | listed, among=used)

    def _heightmap(self, name: str) -> np.ndarray:
        return self.resources.heightmap(name)


def _stats_text(stats: dict[str, dict[str, int]]) -> str:
    return ", ".join(f"{kind} {v['count']} ({v['bytes']} B)" for kind, v in stats.items())
