"""Timed input for a game with no one at the keyboard: tests, CI, recorded demos.

An input script is a TOML file of events, each at a time in seconds from the start:

    fps = 60                                  # the fixed step every frame covers
    [[events]]
    at = 0.5
    key = "w"                                 # a key, "mouse:left" or "gamepad:a"
    state = "down"                            # down, up, or tap (down, then up a frame on)
    [[events]]
    at = 1.0
    mouse = [640, 360]                        # the pointer moves there (window pixels)
    [[events]]
    at = 1.2
    click = "left"                            # a button tap where the pointer is
    [[events]]
    at = 2.0
    text = "hello"
    [[events]]
    at = 2.5
    wheel = 1

Events go to the app's :class:`~engine.controls.Controls` by name, as a window's would;
with a fixed step a run is deterministic: the same script gives the same frames.
"""

from __future__ import annotations

import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from engine.errors import TarnError
from engine.input_map import check_name

STATES = ("down", "up", "tap")
DEFAULT_FPS = 60.0
KINDS = ("key", "mouse", "click", "text", "wheel")


class Target(Protocol):
    """What a script drives: :class:`engine.controls.Controls` has these."""

    def key_down(self, name: str) -> None: ...
    def key_up(self, name: str) -> None: ...
    def button_down(self, button: str, x: float | None = None, y: float | None = None) -> None: ...
    def button_up(self, button: str) -> None: ...


@dataclass(frozen=True)
class ScriptEvent:
    at: float
    kind: str
    value: Any
    state: str = "down"


@dataclass
class InputScript:
    """The events of one script, in time order, and the step each frame covers."""

    events: list[ScriptEvent] = field(default_factory=list)
    fps: float = DEFAULT_FPS
    path: Path | None = None

    @property
    def dt(self) -> float:
        return 1.0 / self.fps

    @classmethod
    def load(cls, path: Path) -> InputScript:
        """Read and check a script; every problem names the file and the event."""
        try:
            data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
        except OSError as exc:
            raise TarnError(f"input script {path}: cannot read it: {exc.strerror or exc}") from None
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise TarnError(f"input script {path}: not a TOML file: {exc}") from None
        return cls.parse(data, str(path), Path(path))

    @classmethod
    def parse(cls, data: dict[str, Any], where: str = "input script", path: Path | None = None):
        unknown = set(data) - {"fps", "events"}
        if unknown:
            raise TarnError(f"{where}: unknown keys {sorted(unknown)} (fps, events)")
        fps = data.get("fps", DEFAULT_FPS)
        if isinstance(fps, bool) or not isinstance(fps, int | float) or not 1 <= fps <= 1000:
            raise TarnError(f"{where}: fps must be a number from 1 to 1000, not {fps!r}")
        items = data.get("events", [])
        if not isinstance(items, list):
            raise TarnError(f"{where}: events must be an array of [[events]] tables")
        events = [_event(item, f"{where} event #{i + 1}") for i, item in enumerate(items)]
        events.sort(key=lambda e: e.at)  # stable: same-time events keep the file's order
        return cls(events, float(fps), path)


def _event(item: Any, where: str) -> ScriptEvent:
    if not isinstance(item, dict):
        raise TarnError(f"{where}: expected a table, not {item!r}")
    at = item.get("at")
    if isinstance(at, bool) or not isinstance(at, int | float) or at < 0:
        raise TarnError(f"{where}: 'at' must be the seconds from the start (0 or more)")
    kinds = [k for k in KINDS if k in item]
    unknown = set(item) - {"at", "state", *KINDS}
    if len(kinds) != 1 or unknown:
        raise TarnError(f"{where}: give exactly one of {', '.join(KINDS)} (and at, state)")
    kind = kinds[0]
    value = item[kind]
    state = item.get("state", "down" if kind == "key" else "tap")
    if state not in STATES:
        raise TarnError(f"{where}: state must be one of {', '.join(STATES)}, not {state!r}")
    if kind == "key":
        value = check_name(value, where)
    elif kind == "click":
        if value not in ("left", "middle", "right"):
            raise TarnError(f"{where}: click is left, middle or right, not {value!r}")
    elif kind == "mouse":
        ok = isinstance(value, list) and len(value) == 2
        if not ok or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
            raise TarnError(f"{where}: mouse is [x, y] in window pixels, not {value!r}")
        value = (float(value[0]), float(value[1]))
    elif kind == "text" and not isinstance(value, str):
        raise TarnError(f"{where}: text must be text, not {value!r}")
    elif kind == "wheel" and (isinstance(value, bool) or not isinstance(value, int | float)):
        raise TarnError(f"{where}: wheel is the notches turned, not {value!r}")
    return ScriptEvent(float(at), kind, value, state)


class ScriptPlayer:
    """Feeds a script's events to the app between frames, by the script's own clock.

    Called once a frame before the systems run (``app.add_between_frames``). Frame k
    covers scene time [(k - 1) dt, k dt); an event at t reaches the first frame that
    starts at or after t, so a key down at 0 and up at 0.4 is held for exactly 0.4 s of
    steps. A ``tap`` releases one frame after its press: pressed for exactly one frame.
    """

    def __init__(self, script: InputScript, target: Callable[[], Any]) -> None:
        self.script = script
        self.target = target  # -> Controls (the app makes them when the window opens)
        self.frame = 0
        self._next = 0
        self._release: list[Callable[[], None]] = []
        self._pointer: tuple[float, float] = (0.0, 0.0)

    @property
    def finished(self) -> bool:
        return self._next >= len(self.script.events) and not self._release

    def __call__(self, app: Any) -> None:
        controls = self.target()
        for release in self._release:
            release()
        self._release = []
        starts = self.frame * self.script.dt + 1e-9  # this frame covers [starts, starts + dt)
        self.frame += 1
        events = self.script.events
        while self._next < len(events) and events[self._next].at <= starts:
            self._send(app, controls, events[self._next])
            self._next += 1

    def _send(self, app: Any, controls: Any, event: ScriptEvent) -> None:
        if event.kind == "key":
            name = str(event.value)
            if event.state in ("down", "tap"):
                controls.key_down(name)
            if event.state == "up":
                controls.key_up(name)
            elif event.state == "tap":
                self._release.append(lambda: controls.key_up(name))
        elif event.kind == "click":
            button = str(event.value)
            if event.state in ("down", "tap"):
                controls.button_down(button, *self._pointer)
            if event.state == "up":
                controls.button_up(button)
            elif event.state == "tap":
                self._release.append(lambda: controls.button_up(button))
        elif event.kind == "mouse":
            x, y = event.value
            px, py = self._pointer
            app.input.move_mouse(x - px, y - py, x, y)
            self._pointer = (x, y)
        elif event.kind == "text":
            app.input.type_text(str(event.value))
        elif event.kind == "wheel":
            app.input.turn_wheel(float(event.value))


class ScreenshotsAt:
    """Save the frames a run asks for (``--screenshot-at N:PATH``; frames count from 1)."""

    def __init__(self, shots: list[tuple[int, Path]]) -> None:
        self.shots = sorted(shots, key=lambda shot: shot[0])

    def __call__(self, app: Any) -> None:
        frame = app.frames + 1  # the frame about to be made
        for number, path in self.shots:
            if number == frame:
                app.request_screenshot(path)


def parse_screenshot_at(text: str) -> tuple[int, Path]:
    """``N:PATH`` as (N, PATH); N a frame number from 1."""
    number, sep, path = text.partition(":")
    if not sep or not path or not number.strip().isdigit() or int(number) < 1:
        raise ValueError(f"expected N:PATH with N a frame number from 1, got {text!r}")
    return int(number), Path(path)
