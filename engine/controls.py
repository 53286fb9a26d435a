"""The player's controls: window events to input names, and the command keys.

pyglet's key codes become names here, at the window's edge (``"w"``, ``"f12"``,
``"mouse:left"``), and go to :class:`~engine.input.InputState`, whose bindings make them
actions (systems read intentions, never key codes). An input script or a test calls
:meth:`Controls.key_down` and friends with the same names and no window. Some keys are
also commands (F1 help, F3 stats, F4 debug view, M anti-aliasing, P pause, G walk, 1-9
toggle a pass, F10 where am I, F12 screenshot, Esc, Q).
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Protocol

from engine.camera_controller import WALK, toggle_mode
from engine.components import Camera, FlyCamera
from engine.input_map import key_name
from engine.render.debug_views import next_view
from engine.render.frame import active_camera
from engine.render.pass_base import RenderPass, is_overlay

if TYPE_CHECKING:
    from engine.clock import SceneClock
    from engine.components import OverlayState
    from engine.input import InputState
    from engine.render.pipeline import Pipeline
    from engine.world import World


class ControlledApp(Protocol):
    """What the controls drive: the window app (:class:`engine.app.App`) has all of it.

    A protocol, not an import, so the app and its controls do not import each other.
    """

    world: World
    debug_view: str

    @property
    def input(self) -> InputState: ...
    @property
    def clock(self) -> SceneClock: ...
    @property
    def window(self) -> Any: ...
    @property
    def overlay(self) -> OverlayState: ...
    @property
    def pipeline(self) -> Pipeline: ...
    def notify(self, message: str) -> None: ...
    def quit(self) -> None: ...
    def request_screenshot(self) -> None: ...
    def toggle_msaa(self) -> None: ...
    def refresh_stats(self, now: float, force: bool = False) -> None: ...


HELP_LINES = (
    "Tarn - controls",
    "click / any key  capture the mouse",
    "mouse            look around",
    "W A S D          move",
    "Space / C        rise / sink (walking: Space jumps)",
    "G                walk on the ground / fly",
    "Shift            faster",
    "mouse wheel      change flying speed",
    "P                pause time",
    "1-9              toggle a pass",
    "M                anti-aliasing on / off",
    "F1               this help",
    "F3               stats",
    "F4               debug view: wireframe, normals, depth, uv, lights",
    "F10              print the camera",
    "F12              screenshot",
    "Esc              release the mouse",
    "Esc again, Q     quit",
)


class EventSource(Protocol):
    """What :meth:`Controls.attach` needs of a window (pyglet's, or a test's stand-in)."""

    def push_handlers(self, *args: Any, **kwargs: Any) -> None: ...


class Controls:
    """What each key, click and wheel turn does to the app it controls."""

    def __init__(self, app: ControlledApp) -> None:
        self.app = app
        self.commands: dict[str, Callable[[], None]] = self._command_keys()
        self._first_input = True

    def attach(self, window: EventSource) -> None:
        """Push one handler frame holding every handler we use.

        Pushed explicitly, with no ``@window.event``, so nothing can replace a handler
        pushed earlier (pyglet installs decorated handlers in the topmost frame).
        """
        window.push_handlers(
            on_key_press=self.on_key_press,
            on_key_release=self.on_key_release,
            on_mouse_motion=self.on_mouse_motion,
            on_mouse_drag=self.on_mouse_drag,
            on_mouse_press=self.on_mouse_press,
            on_mouse_release=self.on_mouse_release,
            on_mouse_scroll=self.on_mouse_scroll,
            on_text=self.on_text,
            on_deactivate=self.on_deactivate,
            on_close=self.on_close,
        )

    # ---- commands --------------------------------------------------------------------

    def scene_passes(self) -> list[RenderPass]:
        """The passes number keys toggle: 1 is the first scene pass, and so on."""
        return [p for p in self.app.pipeline.passes if not is_overlay(p)][:9]

    def pass_keys(self) -> dict[str, str]:
        return {p.name: str(i + 1) for i, p in enumerate(self.scene_passes())}

    def toggle_pass(self, number: int) -> None:
        passes = self.scene_passes()
        if 1 <= number <= len(passes):
            render_pass = passes[number - 1]
            render_pass.enabled = not render_pass.enabled
            state = "on" if render_pass.enabled else "off"
            self.app.notify(f"pass {number} {render_pass.name} {state}")
            self.app.refresh_stats(time.perf_counter(), force=True)

    def toggle_help(self) -> None:
        self.app.overlay.help = not self.app.overlay.help

    def toggle_stats(self) -> None:
        overlay = self.app.overlay
        overlay.stats = not overlay.stats
        # GPU timer queries only while someone is looking at their numbers.
        self.app.pipeline.measure_gpu = overlay.stats
        self.app.notify(f"stats overlay {'on' if overlay.stats else 'off'}")
        self.app.refresh_stats(time.perf_counter(), force=True)

    def cycle_debug_view(self) -> None:
        """F4: the next debug view (lit, wireframe, normals, depth, uv, light radii)."""
        app = self.app
        app.debug_view = next_view(app.debug_view)
        app.notify(f"debug view {app.debug_view} (F4: next)")
        app.refresh_stats(time.perf_counter(), force=True)

    def toggle_pause(self) -> None:
        clock = self.app.clock
        clock.paused = not clock.paused
        self.app.notify(f"time {'paused' if clock.paused else 'running'} at {clock.time:.2f} s")

    def toggle_walk(self) -> None:
        """G: walk on the terrain (feet on the ground, gravity, Space jumps) or fly."""
        world = self.app.world
        camera = active_camera(world)
        for _, (cam, fly) in world.query(Camera, FlyCamera):
            if cam is camera:
                mode = toggle_mode(fly)
                height = fly.eye_height if mode == WALK else fly.clearance
                what = "eye" if mode == WALK else "clearance"
                self.app.notify(f"{mode} mode ({what} {height:g} above the ground; G switches)")
                self.app.refresh_stats(time.perf_counter(), force=True)
                return

    def report_camera(self) -> None:
        """Say where the camera is, as the options that would start a still or game there."""
        camera = active_camera(self.app.world)
        x, y, z = (float(v) for v in camera.position)
        self.app.notify(
            f"camera --camera-pos {x:.2f},{y:.2f},{z:.2f} --yaw {camera.yaw:.3f} "
            f"--pitch {camera.pitch:.3f} --fov {camera.fov:g}"
        )

    def mouse_look(self) -> bool:
        """Whether the active camera wants mouse-look (``mouse = "look"``), not a pointer."""
        camera = active_camera(self.app.world)
        return camera is None or getattr(camera, "mouse", "look") == "look"

    def capture_mouse(self, captured: bool) -> None:
        """Mouse-look on (pointer hidden and held by the window) or off."""
        state = self.app.input
        if captured and not self.mouse_look():
            return  # a pointer game keeps its pointer
        if captured == state.captured:
            return
        state.captured = captured
        self.app.window.set_exclusive_mouse(captured)
        self.app.notify("mouse captured (Esc releases it)" if captured else "mouse released")

    def escape(self) -> None:
        if self.app.input.captured:
            self.capture_mouse(False)
        else:
            self.app.quit()

    def _command_keys(self) -> dict[str, Callable[[], None]]:
        app = self.app
        commands: dict[str, Callable[[], None]] = {
            "escape": self.escape,
            "q": app.quit,
            "f1": self.toggle_help,
            "f3": self.toggle_stats,
            "f4": self.cycle_debug_view,
            "f10": self.report_camera,
            "f12": app.request_screenshot,
            "p": self.toggle_pause,
            "g": self.toggle_walk,
            "m": app.toggle_msaa,
        }
        for number in range(1, 10):
            for name in (str(number), f"num_{number}"):
                commands[name] = functools.partial(self.toggle_pass, number)
        return commands

    # ---- window events ---------------------------------------------------------------

    def first_touch(self) -> None:
        """The first click or key press starts mouse-look (when the camera looks with the
        mouse) and puts the help away."""
        if self._first_input:
            self._first_input = False
            self.app.overlay.help = False
            self.capture_mouse(True)

    # ---- input by name (the window's events and input scripts both come here) --------

    def key_down(self, name: str) -> None:
        """A key went down: its actions are pressed, and a command key does its command."""
        command = self.commands.get(name)
        if command not in (self.escape, self.app.quit):  # quitting keys never capture
            self.first_touch()
        self.app.input.key_down(name)
        if command is not None:
            command()

    def key_up(self, name: str) -> None:
        self.app.input.key_up(name)

    def button_down(self, button: str, x: float | None = None, y: float | None = None) -> None:
        """A mouse button (``left``, ``middle``, ``right``) went down at window (x, y)."""
        if x is not None and y is not None:
            self.app.input.move_mouse(0.0, 0.0, x, y)
        self.first_touch()
        self.capture_mouse(True)  # a click after Esc captures the mouse again (look mode)
        self.app.input.key_down(f"mouse:{button}")

    def button_up(self, button: str) -> None:
        self.app.input.key_up(f"mouse:{button}")

    def set_axis(self, name: str, value: float) -> None:
        """A gamepad stick or trigger moved (``gamepad:leftx``: -1..1)."""
        self.app.input.set_gamepad_axis(name, value)

    # ---- window events ----------------------------------------------------------------

    def on_key_press(self, symbol: int, modifiers: int) -> bool:
        self.key_down(_symbol_name(symbol))
        return True  # handled: pyglet's default would close the window on Esc

    def on_key_release(self, symbol: int, modifiers: int) -> bool:
        self.key_up(_symbol_name(symbol))
        return True

    def on_text(self, text: str) -> None:
        self.app.input.type_text(text)

    def on_mouse_motion(self, x: int, y: int, dx: float, dy: float) -> None:
        self.app.input.move_mouse(dx, dy, x, y)

    def on_mouse_drag(
        self, x: int, y: int, dx: float, dy: float, buttons: int, modifiers: int
    ) -> None:
        self.app.input.move_mouse(dx, dy, x, y)

    def on_mouse_press(self, x: int, y: int, button: int, modifiers: int) -> None:
        self.button_down(_button_name(button), x, y)

    def on_mouse_release(self, x: int, y: int, button: int, modifiers: int) -> None:
        self.button_up(_button_name(button))

    def on_mouse_scroll(self, x: int, y: int, scroll_x: float, scroll_y: float) -> None:
        self.app.input.turn_wheel(scroll_y)

    def on_deactivate(self) -> None:
        # Keys released while another window has focus never reach us: forget them all.
        self.app.input.release_all()

    def on_close(self) -> bool:
        self.app.quit()
        return True  # we close the window ourselves, after releasing GL objects


def _symbol_name(symbol: int) -> str:
    from pyglet.window import key  # only where a window exists: importing it opens one

    return key_name(key.symbol_string(symbol))


def _button_name(button: int) -> str:
    from pyglet.window import mouse

    return {mouse.LEFT: "left", mouse.MIDDLE: "middle", mouse.RIGHT: "right"}.get(
        button, f"button{button}"
    )
