"""What the player did during one frame: keys, actions, the mouse, text and gamepads.

Everything arrives by name (``"w"``, ``"space"``, ``"mouse:left"``, ``"gamepad:a"``) and
goes through an :class:`~engine.input_map.InputMap` to actions (``"forward"``,
``"jump"``), so systems read intentions, a scene can rebind them, and an input script or
a test drives a game with no window at all: pyglet's key codes become names only at the
window's edge (:mod:`engine.controls`).

Edges follow the frame: a key pressed since the last frame is *pressed* for exactly the
one frame whose systems run next, *held* until it is released, and *released* for the
frame after its release. A press and release between two frames count as both.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from engine.input_map import InputMap

MOUSE_BUTTONS = ("left", "middle", "right")


@dataclass
class InputState:
    """Held keys and actions with their edges, the mouse, text typed, gamepad axes.

    ``dt`` is the real time the frame covers, not scene time: pausing the animation must
    not freeze the camera. ``mouse_dx``/``mouse_dy`` are look motion, counted only while
    the window holds the pointer (``captured``); ``mouse_x``/``mouse_y`` are where the
    pointer is, in window pixels from the bottom-left corner (pyglet's), always.
    """

    bindings: InputMap = field(default_factory=InputMap.default)
    held: set[str] = field(default_factory=set)  # actions held now
    pressed: set[str] = field(default_factory=set)  # actions pressed for this frame
    released: set[str] = field(default_factory=set)  # actions released for this frame
    keys: set[str] = field(default_factory=set)  # key and button names held now
    keys_pressed: set[str] = field(default_factory=set)
    keys_released: set[str] = field(default_factory=set)
    mouse_x: float = 0.0
    mouse_y: float = 0.0
    mouse_dx: float = 0.0
    mouse_dy: float = 0.0
    scroll: float = 0.0
    text: str = ""  # characters typed since the last frame
    gamepad_axes: dict[str, float] = field(default_factory=dict)  # "gamepad:leftx" -> -1..1
    captured: bool = False
    dt: float = 0.0
    # Edges seen since the last frame began, published to the frame by begin_frame.
    _incoming_pressed: set[str] = field(default_factory=set, repr=False)
    _incoming_released: set[str] = field(default_factory=set, repr=False)
    _incoming_keys_pressed: set[str] = field(default_factory=set, repr=False)
    _incoming_keys_released: set[str] = field(default_factory=set, repr=False)

    # ---- what the window (or a script) tells it ---------------------------------------

    def key_down(self, name: str) -> None:
        """A key, mouse button or gamepad button went down; its actions are pressed."""
        name = name.lower()
        if name in self.keys:
            return  # auto-repeat: still held, not pressed again
        self.keys.add(name)
        self._incoming_keys_pressed.add(name)
        for action in self.bindings.actions_for(name):
            if action not in self.held:
                self.held.add(action)
                self._incoming_pressed.add(action)

    def key_up(self, name: str) -> None:
        """A key or button went up; an action is released when no key of it is held."""
        name = name.lower()
        if name not in self.keys:
            return
        self.keys.discard(name)
        self._incoming_keys_released.add(name)
        for action in self.bindings.actions_for(name):
            if action in self.held and not (self.bindings.keys_for(action) & self.keys):
                self.held.discard(action)
                self._incoming_released.add(action)

    def press(self, action: str) -> None:
        """Hold an action directly (no key), as a test or a plugin's own device would."""
        if action not in self.held:
            self.held.add(action)
            self._incoming_pressed.add(action)

    def release(self, action: str) -> None:
        if action in self.held:
            self.held.discard(action)
            self._incoming_released.add(action)

    def release_all(self) -> None:
        """Forget held keys: a window that loses focus never hears their release."""
        for name in list(self.keys):
            self.key_up(name)
        for action in list(self.held):
            self.release(action)

    def move_mouse(
        self, dx: float, dy: float, x: float | None = None, y: float | None = None
    ) -> None:
        """The pointer moved; look motion (``mouse_dx``/``dy``) counts only while captured."""
        if self.captured:
            self.mouse_dx += dx
            self.mouse_dy += dy
        if x is not None and y is not None:
            self.mouse_x, self.mouse_y = float(x), float(y)
        else:
            self.mouse_x += dx
            self.mouse_y += dy

    def turn_wheel(self, notches: float) -> None:
        self.scroll += notches

    def type_text(self, text: str) -> None:
        self.text += text

    def set_gamepad_axis(self, name: str, value: float) -> None:
        self.gamepad_axes[name.lower()] = float(value)

    def rebind(self, bindings: InputMap) -> None:
        """Use other bindings from now on; whatever is held stays held under them."""
        held_keys = set(self.keys)
        self.release_all()
        self.bindings = bindings
        for name in held_keys:
            self.key_down(name)

    # ---- what systems read -------------------------------------------------------------

    def is_held(self, action: str) -> bool:
        """True while the action (or, given a key name, that key) is held."""
        return action in self.held or action.lower() in self.keys

    def was_pressed(self, action: str) -> bool:
        """True for the one frame after the action (or key) went down."""
        return action in self.pressed or action.lower() in self.keys_pressed

    def was_released(self, action: str) -> bool:
        """True for the one frame after the action (or key) went up."""
        return action in self.released or action.lower() in self.keys_released

    def axis(self, name: str) -> float:
        """An axis of the bindings in -1..1: its positive keys minus its negative ones,
        or its gamepad stick past the dead zone, whichever is further from 0."""
        spec = self.bindings.axes.get(name)
        if spec is None:
            return 0.0
        keys = sum(1.0 for k in spec.positive if k in self.keys) - sum(
            1.0 for k in spec.negative if k in self.keys
        )
        value = max(-1.0, min(1.0, keys))
        for stick in spec.gamepad:
            raw = self.gamepad_axes.get(stick, 0.0)
            if abs(raw) > spec.dead_zone and abs(raw) > abs(value):
                value = (
                    (abs(raw) - spec.dead_zone) / (1.0 - spec.dead_zone) * (1 if raw > 0 else -1)
                )
        return value

    @property
    def mouse_buttons(self) -> set[str]:
        """Mouse buttons held now (``left``, ``middle``, ``right``)."""
        return {b for b in MOUSE_BUTTONS if f"mouse:{b}" in self.keys}

    # ---- the frame ---------------------------------------------------------------------

    def begin_frame(self, dt: float) -> None:
        """Publish the edges that arrived since the last frame to this frame's systems."""
        self.dt = dt
        self.pressed, self._incoming_pressed = self._incoming_pressed, set()
        self.released, self._incoming_released = self._incoming_released, set()
        self.keys_pressed, self._incoming_keys_pressed = self._incoming_keys_pressed, set()
        self.keys_released, self._incoming_keys_released = self._incoming_keys_released, set()

    def end_frame(self) -> None:
        """Drop this frame's motion, wheel, text and edges once the systems have read them."""
        self.mouse_dx = self.mouse_dy = self.scroll = 0.0
        self.text = ""
        self.pressed, self.released = set(), set()
        self.keys_pressed, self.keys_released = set(), set()
