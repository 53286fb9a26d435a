"""What the player did during one frame: held actions, mouse motion and wheel.

Keys are mapped to action names (``forward``, ``fast``, ...) as they arrive, so systems
read intentions, never key codes, and tests can drive them without a window.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class InputState:
    """Held actions, and mouse motion and wheel turns accumulated since the last frame.

    ``dt`` is the real time the frame covers, not scene time: pausing the animation must
    not freeze the camera. Mouse motion counts only while the mouse is ``captured``.
    """

    held: set[str] = field(default_factory=set)
    mouse_dx: float = 0.0
    mouse_dy: float = 0.0
    scroll: float = 0.0
    captured: bool = False
    dt: float = 0.0

    def press(self, action: str) -> None:
        self.held.add(action)

    def release(self, action: str) -> None:
        self.held.discard(action)

    def release_all(self) -> None:
        """Forget held keys: a window that loses focus never hears their release."""
        self.held.clear()

    def is_held(self, action: str) -> bool:
        return action in self.held

    def move_mouse(self, dx: float, dy: float) -> None:
        if self.captured:
            self.mouse_dx += dx
            self.mouse_dy += dy

    def turn_wheel(self, notches: float) -> None:
        self.scroll += notches

    def begin_frame(self, dt: float) -> None:
        self.dt = dt

    def end_frame(self) -> None:
        """Drop this frame's motion and wheel once the systems have read them."""
        self.mouse_dx = self.mouse_dy = self.scroll = 0.0


def default_key_bindings() -> dict[int, str]:
    """pyglet key symbols for each movement action (WASD and the arrow keys).

    pyglet is imported here, not at module level: importing ``pyglet.window`` opens the
    display, which must not happen on a machine that has none.
    """
    from pyglet.window import key

    return {
        key.W: "forward",
        key.UP: "forward",
        key.S: "back",
        key.DOWN: "back",
        key.A: "left",
        key.LEFT: "left",
        key.D: "right",
        key.RIGHT: "right",
        key.SPACE: "up",
        key.C: "down",
        key.LSHIFT: "fast",
        key.RSHIFT: "fast",
    }
