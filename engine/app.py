"""The windowed application: a pyglet window and the frame loop.

One frame is: window events (input, :mod:`engine.controls`) -> between-frames steps
(shader and scene hot reload, :mod:`engine.live_reload`; contained, :mod:`engine.steps`)
-> esper processors (camera controller, the installed systems: the update) -> the render
pipeline into our own offscreen framebuffer -> copy to the window -> swap. Update never
draws and render never changes entities; :mod:`engine.loop_stats` measures the phases.
"""

from __future__ import annotations

import functools
import logging
import signal
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import moderngl

from engine.atomic_write import save_image
from engine.audio import open_audio
from engine.clock import SceneClock
from engine.components import (
    FrameStats,
    Name,
    OverlayState,
    ReloadErrors,
)
from engine.controls import HELP_LINES, Controls
from engine.errors import TarnError
from engine.gamepads import open_gamepads
from engine.gameplay.commands import Commands
from engine.gameplay.context import FrameContext
from engine.gameplay.events import Events
from engine.gameplay.runner import SystemRunner
from engine.headless_window import open_headless
from engine.input import InputState
from engine.loop_stats import LoopStats, PhaseTimes
from engine.plugins import Plugins, discover_plugins
from engine.render.gl_calls import load_raw_gl
from engine.render.pipeline import Pipeline
from engine.render.present import Presenter
from engine.render.target import SceneTarget, supported_samples
from engine.renderer import fewer_samples_message, frame_samples
from engine.resources.finder import AssetFinder
from engine.resources.manager import ResourceManager
from engine.scene import Scene
from engine.scene.loader import SceneLoader
from engine.scene_switch import SceneSwitch
from engine.screenshots import save_screenshot
from engine.session import Session, setup_or_release
from engine.steps import Contained, step_label
from engine.window import WindowOptions, open_window
from engine.world import World

if TYPE_CHECKING:
    import pyglet.window

log = logging.getLogger(__name__)

Notify = Callable[[str], None]
BetweenFrames = Callable[["App"], None]

__all__ = ["HELP_LINES", "App", "AppOptions", "build_app_pipeline", "setup_or_release"]


@dataclass
class AppOptions:
    """How the window opens, what it draws, and when the loop stops.

    ``passes`` names the scene passes to run (None: every registered one); overlay
    passes (those of the overlay phase) always run, after them.
    ``max_frames`` quits after that many frames (smoke tests, benchmarks).
    ``max_dt`` caps one frame's step, so a stall never flings the camera across the map.
    ``msaa`` is the samples a pixel (None: the scene's ``antialiasing``, else the default).
    ``headless`` plays with no window (EGL; events come only from a script) and
    ``fixed_dt`` makes every frame the same step, so a scripted run is deterministic.
    """

    size: tuple[int, int] = (1280, 720)
    fullscreen: bool = False
    vsync: bool = True
    max_frames: int | None = None
    title: str = "Tarn"
    passes: Sequence[str] | None = None
    screenshot_dir: Path = Path("screenshots")
    show_help: bool = True
    max_dt: float = 0.25
    msaa: int | None = None
    headless: bool = False  # no window: an EGL context, nothing presented
    fixed_dt: float | None = None  # every frame covers exactly this (input scripts, tests)


def build_app_pipeline(passes: Sequence[str] | None, plugins: Plugins | None = None) -> Pipeline:
    """The scene passes (None: every registered one), then every overlay pass."""
    return Pipeline.build(passes, None if plugins is None else plugins.passes, overlays=True)


@dataclass
class _Handles:
    """GL-side objects the app owns while open; released in reverse order at close."""

    window: Any = None
    ctx: moderngl.Context | None = None
    presenter: Presenter | None = None
    target: SceneTarget | None = None
    gamepads: list[Any] = field(default_factory=list)


class App:
    """Play a world in a window until the player quits; :meth:`run` returns the exit status.

    The world is built by the caller (a level, a scene file); the app adds a fly-camera
    controller and the installed systems (``plugins.systems``: the water's flow and any
    plugin's) if the world lacks them, and an entity carrying :class:`OverlayState` and
    :class:`FrameStats` for the overlay passes. ``plugins`` is what the installed packages
    provide (None: found when the window opens).
    """

    def __init__(
        self,
        world: World,
        assets: AssetFinder,
        shader_roots: Sequence[str | Path],
        options: AppOptions | None = None,
        notify: Notify | None = None,
        plugins: Plugins | None = None,
        scene: Scene | None = None,
        loader: SceneLoader | None = None,
    ) -> None:
        self.world = world
        self.assets = assets
        self.shader_roots = list(shader_roots)
        self.options = options or AppOptions()
        self.notify: Notify = notify or log.info
        self._between: list[BetweenFrames] = []
        self.session = Session(world, plugins, scene, loader)
        services = self.session.services
        services.screenshot, services.quit = self.request_screenshot, self.quit
        services.load_scene, services.view_size = self.load_scene, self._view_size
        self._switch = SceneSwitch()
        self._between.append(self._switch)
        self.frames = 0
        self.stats = LoopStats()
        self.controls = Controls(self)
        self.contained = Contained()
        self.exit_status = 0  # 128 + the signal number after SIGINT or SIGTERM
        self._handles = _Handles()
        self._overlay_entity: int | None = None
        self._errors_entity: int | None = None
        self._overlay: OverlayState | None = None  # the component on that entity
        self._stats: FrameStats | None = None
        self._quit = False
        self._screenshot = False
        self._screenshot_paths: list[Path] = []
        self._last_start: float | None = None
        self._msaa_off = False  # M switched anti-aliasing off for now

    # ---- public surface ------------------------------------------------------------

    @property
    def window(self) -> pyglet.window.Window:
        return self._handles.window

    @property
    def ctx(self) -> moderngl.Context:
        if self._handles.ctx is None:
            raise TarnError("the app's window is not open")
        return self._handles.ctx

    # The game side lives in the session; these read through to it.

    @property
    def plugins(self) -> Plugins | None:
        return self.session.plugins

    @property
    def scene(self) -> Scene | None:
        return self.session.scene

    @property
    def loader(self) -> SceneLoader | None:
        return self.session.loader

    @property
    def input(self) -> InputState:
        return self.session.input

    @property
    def clock(self) -> SceneClock:
        return self.session.clock

    @property
    def events(self) -> Events:
        return self.session.events

    @property
    def commands(self) -> Commands:
        return self.session.commands

    @property
    def context(self) -> FrameContext:
        return self.session.context

    @property
    def runner(self) -> SystemRunner:
        return self.session.runner

    @property
    def resources(self) -> ResourceManager:
        if not self.session.is_open:
            raise TarnError("the app's window is not open")
        return self.session.resources

    @property
    def pipeline(self) -> Pipeline:
        if not self.session.is_open:
            raise TarnError("the app's window is not open")
        return self.session.pipeline

    @property
    def debug_view(self) -> str:
        """How frames are shaded: ``lit`` (the game), or a debug view (F4 cycles them)."""
        if not self.session.is_open:
            raise TarnError("the app's window is not open")
        return self.session.debug_view

    @debug_view.setter
    def debug_view(self, view: str) -> None:
        if not self.session.is_open:
            raise TarnError("the app's window is not open")
        self.session.debug_view = view

    @property
    def overlay(self) -> OverlayState:
        if self._overlay is None:
            raise TarnError("the app's window is not open")
        return self._overlay

    @property
    def phases(self) -> Sequence[PhaseTimes]:
        return self.stats.phases

    def replace_pipeline(self, pipeline: Pipeline, set_up: bool = False) -> None:
        """Swap in another pipeline between frames (a reloaded scene's new pass order).

        The new one is set up on the app's context first (unless ``set_up`` says the caller
        did); if that fails it is released and the old one keeps drawing. Passes both share
        keep their on/off state and GPU timing stays as it was; the old one is then released.
        """
        if not self.session.is_open:
            raise TarnError("the app's window is not open")
        self.session.replace_pipeline(pipeline, set_up)

    def add_between_frames(self, callback: BetweenFrames) -> None:
        """Run ``callback(app)`` every frame after input and before the systems.

        For work that must happen between two frames with the context current: swapping
        in reloaded shaders or textures, loading a level, and the like. Whatever it
        raises is contained (see :meth:`contain`): the game goes on.
        """
        self._between.append(callback)

    def contain(self, label: str, work: Callable[[], None]) -> None:
        """Run one between-frames step; if it raises anything, report it and go on
        (:class:`engine.steps.Contained`: one log line and a banner line per error)."""
        self.contained.run(label, work)

    def quit(self) -> None:
        """Stop after the current frame; :meth:`run` then releases everything."""
        self._quit = True

    def request_screenshot(self, path: Path | None = None) -> None:
        """Save the next finished frame (overlays included): to ``path``, or under
        ``screenshot_dir`` with a timestamped name."""
        if path is None:
            self._screenshot = True
        else:
            self._screenshot_paths.append(Path(path))

    def load_scene(self, path: Path) -> None:
        """Switch to the scene file at ``path`` between this frame and the next; a file
        that fails keeps the running scene (a banner line says why)."""
        self._switch.request(path)

    def own_entities(self) -> list[int]:
        """The app's own entities (overlay state, the error banner), kept by a switch."""
        return [e for e in (self._overlay_entity, self._errors_entity) if e is not None]

    def scene_switched(self, scene: Scene) -> None:
        """A new scene replaced the world: its camera gets its controller, the scene
        watcher follows its file."""
        self.session.give_camera_its_controller()
        for step in self._between:
            follow = getattr(step, "follow", None)
            if callable(follow):
                follow(scene)

    def set_scene(self, scene: Scene) -> None:
        """The scene now running (a reload's): its bindings, systems and fixed step."""
        self.session.set_scene(scene)

    def _view_size(self) -> tuple[int, int]:
        """Pixels of the view a pick is in: the window's, as the mouse reports them."""
        return (int(self.window.width), int(self.window.height))

    def refresh_stats(self, now: float, force: bool = False) -> None:
        """Copy loop and pipeline numbers into FrameStats while the stats overlay shows."""
        stats = self._stats
        if stats is None or self._overlay is None or not self._overlay.stats:
            return
        if self.stats.due(now, force):
            keys = self.controls.pass_keys()
            self.stats.refresh(
                stats, now, self.pipeline, self.world, self.resources, self.clock, keys
            )

    def run(self) -> int:
        """Open the window, loop until quit, release everything.

        Returns 0, or 130 / 143 when SIGINT (Ctrl-C) / SIGTERM asked it to quit: either
        ends the loop after the current frame, and everything is released as on Q.
        """
        self.open()
        restore = self._quit_on_signals()
        try:
            while not self._quit:
                self.step()
        finally:
            restore()
            self.close()
        if self.exit_status:
            name = signal.Signals(self.exit_status - 128).name
            self.notify(f"quit on {name}; everything released")
        return self.exit_status

    def _quit_on_signals(self) -> Callable[[], None]:
        """SIGINT and SIGTERM quit after the frame; a second one stops at once as before.

        Python only lets the main thread set handlers; elsewhere nothing changes. The
        handler only sets flags: printing from a signal handler can re-enter the stream.
        """
        if threading.current_thread() is not threading.main_thread():
            return lambda: None
        previous: dict[int, Any] = {}

        def handler(signum: int, frame: Any) -> None:
            prior = previous.get(signum)
            if self._quit and callable(prior):  # asked twice: the old behaviour
                prior(signum, frame)
                return
            if self._quit:
                raise KeyboardInterrupt
            self.exit_status = 128 + signum
            self.quit()

        for signum in (signal.SIGINT, signal.SIGTERM):
            previous[signum] = signal.signal(signum, handler)

        def restore() -> None:
            for signum, prior in previous.items():
                signal.signal(signum, prior)

        return restore

    # ---- life cycle ------------------------------------------------------------------

    def open(self) -> None:
        options = self.options
        if self.session.plugins is None:
            self.session.plugins = discover_plugins()
        if options.headless:
            window, ctx = open_headless(options.size)
        else:
            window, ctx = open_window(
                WindowOptions(options.size, options.title, options.fullscreen, options.vsync)
            )
        handles = self._handles
        handles.window, handles.ctx = window, ctx
        try:
            pipeline = build_app_pipeline(options.passes, self.session.plugins)
            # A headless run (a script, a test) is silent by design: one info line says so.
            audio = open_audio(self.assets, enabled=not options.headless)
            self.session.open(ctx, self.assets, self.shader_roots, pipeline, audio)
            handles.presenter = Presenter(ctx, self.session.resources)
            self._install_overlay()
            self.controls.attach(window)
            if not options.headless:
                handles.gamepads = open_gamepads(self.controls)
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        """Release every GL object the app made, then the window; safe to call twice."""
        handles = self._handles
        for gamepad in handles.gamepads:
            gamepad.close()
        handles.gamepads.clear()
        if self._overlay_entity is not None:
            self.world.delete_entity(self._overlay_entity)
            self._overlay_entity = self._overlay = self._stats = None
        if self._errors_entity is not None:
            self.world.delete_entity(self._errors_entity)
            self._errors_entity = None
            self.contained.banner = None
        if handles.presenter is not None:
            handles.presenter.release()
            handles.presenter = None
        if handles.target is not None:
            handles.target.release()
            handles.target = None
        self.session.close()
        if handles.window is not None:
            handles.window.set_exclusive_mouse(False)
            handles.window.close()
            handles.window = None
            if self.options.headless and handles.ctx is not None:
                handles.ctx.release()  # ours: no window owns a headless context
        handles.ctx = None

    def _install_overlay(self) -> None:
        self._overlay = OverlayState(help=self.options.show_help, help_lines=list(HELP_LINES))
        self._stats = FrameStats()
        self._overlay_entity = self.world.create_entity(
            Name("app-overlay"), self._overlay, self._stats
        )
        banner = ReloadErrors()
        self._errors_entity = self.world.create_entity(Name("app-step-errors"), banner)
        self.contained.banner = banner

    # ---- the frame -------------------------------------------------------------------

    def step(self) -> None:
        """One frame: input, between-frames hooks, systems, render, present, swap."""
        handles = self._handles
        start = time.perf_counter()
        dt = 0.0 if self._last_start is None else min(start - self._last_start, self.options.max_dt)
        if self.options.fixed_dt is not None:
            dt = self.options.fixed_dt
        self._last_start = start
        self.stats.frame_started(start)

        handles.window.dispatch_events()
        after_input = time.perf_counter()
        for callback in self._between:
            self.contain(step_label(callback), functools.partial(callback, self))
        after_between = time.perf_counter()

        self.session.update(dt, self.contain)
        self.refresh_stats(after_between)
        after_systems = time.perf_counter()
        if self._quit:
            return

        size = tuple(handles.window.get_framebuffer_size())
        if size[0] <= 0 or size[1] <= 0:  # minimised: nothing to draw into
            time.sleep(0.05)
            return
        target = self._target(size)
        self.overlay.pixel_ratio = size[0] / max(1, handles.window.width)
        assert handles.presenter is not None
        self.session.draw(target.framebuffer, target.size)
        target.resolve()  # screen and screenshot both show the resolved picture
        if self._screenshot:
            self._screenshot = False
            # contained: a full disk or a read-only folder is a banner line, not the end
            self.contain("screenshot", functools.partial(self._save_screenshot, target))
        for path in self._screenshot_paths:
            self.contain(f"screenshot {path}", functools.partial(self._save_to, target, path))
        self._screenshot_paths.clear()
        after_render = time.perf_counter()
        if not self.options.headless:
            handles.presenter.present(target.colour, self.ctx.screen, target.size)
        after_present = time.perf_counter()
        handles.window.flip()
        end = time.perf_counter()

        self.stats.frame_done(
            PhaseTimes(
                input_ms=(after_input - start) * 1e3,
                between_ms=(after_between - after_input) * 1e3,
                systems_ms=(after_systems - after_between) * 1e3,
                render_ms=(after_render - after_systems) * 1e3,
                present_ms=(after_present - after_render) * 1e3,
                swap_ms=(end - after_present) * 1e3,
                frame_ms=(end - start) * 1e3,
            )
        )
        self.frames += 1
        if self.frames == 1:
            info = self.ctx.info
            self.notify(
                f"first frame {target.size[0]}x{target.size[1]} "
                f"(OpenGL {info.get('GL_VERSION', '?')}, {info.get('GL_RENDERER', '?')})"
            )
        if self.options.max_frames is not None and self.frames >= self.options.max_frames:
            self.notify(f"drew {self.frames} frames; quitting")
            self.quit()

    def samples(self) -> int:
        """Samples a pixel the next frame gets (``--msaa``, the scene's, or the default)."""
        if self._msaa_off:
            return 1
        return frame_samples(self.ctx, self.world, self.options.msaa)

    def _target(self, size: tuple[int, int]) -> SceneTarget:
        """The offscreen frame at the window's framebuffer size, remade after a resize or
        when the samples a pixel change (M, a reloaded scene's antialiasing)."""
        handles = self._handles
        samples = self.samples()
        old = handles.target
        if old is not None and old.size == size and old.samples == samples:
            return old
        if old is None or old.samples != samples:
            fewer = fewer_samples_message(self.ctx, self.world, self.options.msaa)
            if fewer is not None and not self._msaa_off:
                log.warning("%s", fewer)
        raw_gl = load_raw_gl(self.ctx)
        try:
            target = SceneTarget(self.ctx, size, samples, raw_gl)
        except TarnError as error:
            if samples <= 1:
                raise  # no frame to draw into at all: nothing to fall back on
            # A driver that cannot make this many samples at this size: play on without.
            log.error("%s; anti-aliasing off (M tries again)", error)
            self._msaa_off = True
            target = SceneTarget(self.ctx, size, 1, raw_gl)
        if old is not None:  # given back only once its replacement exists
            old.release()
            if old.size != size:
                self.notify(f"resized to {size[0]}x{size[1]}")
        handles.target = target
        return target

    def toggle_msaa(self) -> None:
        """M: anti-aliasing off, or back on (at the chosen samples, or 4 if that was 1)."""
        if self.samples() > 1:
            self._msaa_off = True
        else:
            self._msaa_off = False
            if frame_samples(self.ctx, self.world, self.options.msaa) <= 1:
                self.options.msaa = supported_samples(self.ctx, 4)
        samples = self.samples()
        self.notify(f"anti-aliasing {samples}x MSAA" if samples > 1 else "anti-aliasing off")

    def _save_to(self, target: SceneTarget, path: Path) -> None:
        """A screenshot a game or a script asked for, to its own path."""
        saved = save_image(target.read_image(), path)  # atomically: no cut-off PNG
        self.notify(f"screenshot saved to {saved.resolve()}")

    def _save_screenshot(self, target: SceneTarget) -> None:
        path = save_screenshot(target.read_image(), self.options.screenshot_dir)
        self.notify(f"screenshot saved to {path.resolve()}")
