"""A window with no screen: what the app's frame loop needs of one, over an EGL context.

So a game plays headless (an input script, a test in CI, a benchmark) through the very
loop a window runs: the same systems, passes, overlays and screenshots, only no events
arrive but those a script sends, and nothing is presented.
"""

from __future__ import annotations

from typing import Any

import moderngl

from engine.headless import create_headless_context


class HeadlessWindow:
    """Stands in for a pyglet window of a fixed size; every call that would touch a
    screen does nothing."""

    def __init__(self, size: tuple[int, int]) -> None:
        self.width, self.height = size
        self.handlers: list[dict[str, Any]] = []

    def get_framebuffer_size(self) -> tuple[int, int]:
        return (self.width, self.height)

    def push_handlers(self, *args: Any, **kwargs: Any) -> None:
        self.handlers.append(kwargs)

    def dispatch_events(self) -> None:
        pass

    def set_exclusive_mouse(self, exclusive: bool = True) -> None:
        pass

    def flip(self) -> None:
        pass

    def close(self) -> None:
        pass


def open_headless(size: tuple[int, int]) -> tuple[HeadlessWindow, moderngl.Context]:
    return HeadlessWindow(size), create_headless_context()
