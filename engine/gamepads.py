"""Gamepads through ``pyglet.input``: buttons and sticks as input names, like keys.

Buttons become ``gamepad:a``, ``gamepad:start``, ... (the d-pad ``gamepad:dpup`` and so
on); sticks and triggers set the axes ``gamepad:leftx``, ``lefty``, ``rightx``,
``righty``, ``lefttrigger``, ``righttrigger`` (-1..1, up positive) that a scene's
``[input]`` axes read past their dead zones. Where pyglet finds no controller (or cannot
look), there are simply none: one debug line, never an error.
"""

from __future__ import annotations

import logging
from typing import Any, Protocol

log = logging.getLogger(__name__)
_DPAD = (("dpleft", "dpright"), ("dpdown", "dpup"))


class Target(Protocol):
    """What gamepad events go to: :class:`engine.controls.Controls` and its input."""

    def key_down(self, name: str) -> None: ...
    def key_up(self, name: str) -> None: ...
    def set_axis(self, name: str, value: float) -> None: ...


class GamepadHandlers:
    """pyglet ``Controller`` event handlers that forward to a :class:`Target`."""

    def __init__(self, target: Target) -> None:
        self.target = target
        self._dpad: set[str] = set()

    def on_button_press(self, controller: Any, button: str) -> None:
        self.target.key_down(f"gamepad:{button}")

    def on_button_release(self, controller: Any, button: str) -> None:
        self.target.key_up(f"gamepad:{button}")

    def on_stick_motion(self, controller: Any, stick: str, vector: Any) -> None:
        side = stick.removesuffix("stick")  # "leftstick" -> "left"
        x, y = float(vector[0]), float(vector[1])
        self.target.set_axis(f"gamepad:{side}x", x)
        self.target.set_axis(f"gamepad:{side}y", y)

    def on_trigger_motion(self, controller: Any, trigger: str, value: float) -> None:
        self.target.set_axis(f"gamepad:{trigger}", float(value))

    def on_dpad_motion(self, controller: Any, vector: Any) -> None:
        held = set()
        for value, (low, high) in zip((vector[0], vector[1]), _DPAD, strict=True):
            if value < 0:
                held.add(low)
            elif value > 0:
                held.add(high)
        for name in self._dpad - held:
            self.target.key_up(f"gamepad:{name}")
        for name in held - self._dpad:
            self.target.key_down(f"gamepad:{name}")
        self._dpad = held


def open_gamepads(target: Target) -> list[Any]:
    """Open every controller pyglet finds and send its events to ``target``; the caller
    closes them (``controller.close()``)."""
    try:
        import pyglet.input

        controllers = list(pyglet.input.get_controllers())
    except Exception as exc:  # no input back end here: play on with keys and the mouse
        log.debug("no gamepads: %s", exc)
        return []
    opened = []
    for controller in controllers:
        try:
            controller.open()
            controller.push_handlers(GamepadHandlers(target))
            opened.append(controller)
            log.info("gamepad %s connected", getattr(controller, "name", "?"))
        except Exception as exc:
            log.warning("gamepad %s could not be opened: %s", controller, exc)
    return opened
