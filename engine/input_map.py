"""Which keys, buttons and sticks mean which action: the bindings a scene can change.

Names, never key codes, so a scene file, a plugin and an input script all say ``"w"``,
``"space"``, ``"mouse:left"`` or ``"gamepad:a"``. Key names are pyglet's key constants
in lower case with digits bare (``"1"``, ``"num_1"``, ``"f12"``, ``"lshift"``);
``shift``, ``ctrl``, ``alt`` and ``meta`` stand for both sides. The fly and walk cameras
read the same actions a game does (``forward``, ``back``, ``left``, ``right``, ``up``,
``down``, ``fast``), so rebinding them works the same way.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from engine.errors import TarnError

# pyglet.window.key's constant names, lower case (pyglet.window is not imported here: it
# opens the display). Digits are "0".."9" rather than pyglet's "_0".
_LETTERS = [chr(c) for c in range(ord("a"), ord("z") + 1)]
KEY_NAMES = frozenset(
    [
        *_LETTERS,
        *(str(d) for d in range(10)),
        *(f"num_{d}" for d in range(10)),
        *(f"f{n}" for n in range(1, 25)),
        *"backspace tab linefeed clear return enter pause scrolllock sysreq escape home left up"
        " right down pageup pagedown end begin delete select print execute insert undo redo"
        " menu find cancel help break modeswitch scriptswitch function numlock num_space"
        " num_tab num_enter num_f1 num_f2 num_f3 num_f4 num_home num_left num_up num_right"
        " num_down num_prior num_page_up num_next num_page_down num_end num_begin num_insert"
        " num_delete num_equal num_multiply num_add num_separator num_subtract num_decimal"
        " num_divide lshift rshift lctrl rctrl capslock lmeta rmeta lalt ralt lwindows"
        " rwindows lcommand rcommand loption roption space exclamation doublequote hash pound"
        " dollar percent ampersand apostrophe parenleft parenright asterisk plus comma minus"
        " period slash colon semicolon less equal greater question at bracketleft backslash"
        " bracketright asciicircum underscore grave quoteleft braceleft bar braceright"
        " asciitilde".split(),
    ]
)
BOTH_SIDES = {
    "shift": ("lshift", "rshift"),
    "ctrl": ("lctrl", "rctrl"),
    "alt": ("lalt", "ralt"),
    "meta": ("lmeta", "rmeta"),
}
MOUSE_NAMES = frozenset({"mouse:left", "mouse:middle", "mouse:right"})
# pyglet.input.Controller's button and stick names.
GAMEPAD_BUTTONS = frozenset(
    f"gamepad:{b}"
    for b in (
        "a b x y back start guide leftshoulder rightshoulder leftstick rightstick"
        " dpup dpdown dpleft dpright"
    ).split()
)
GAMEPAD_AXES = frozenset(
    f"gamepad:{a}" for a in "leftx lefty rightx righty lefttrigger righttrigger".split()
)
DEFAULT_DEAD_ZONE = 0.15

DEFAULT_ACTIONS: dict[str, tuple[str, ...]] = {
    "forward": ("w", "up"),
    "back": ("s", "down"),
    "left": ("a", "left"),
    "right": ("d", "right"),
    "up": ("space",),
    "down": ("c",),
    "fast": ("shift",),
}


def key_name(symbol_string: str) -> str:
    """pyglet's ``key.symbol_string(symbol)`` (``"W"``, ``"_1"``) as a binding name."""
    name = symbol_string.lower()
    return name[1:] if len(name) == 2 and name[0] == "_" and name[1].isdigit() else name


def expand(name: str) -> tuple[str, ...]:
    """A binding name as the concrete names it stands for (``shift``: both shifts)."""
    name = name.lower()
    return BOTH_SIDES.get(name, (name,))


def check_name(name: Any, where: str) -> str:
    """A binding name, lower-cased; anything else is an error naming ``where``."""
    if not isinstance(name, str):
        raise TarnError(f"{where}: a key name must be text, not {name!r}")
    lower = name.lower()
    known = KEY_NAMES | MOUSE_NAMES | GAMEPAD_BUTTONS | set(BOTH_SIDES)
    if lower in known:
        return lower
    near = difflib.get_close_matches(lower, sorted(known), n=1)
    hint = f" (did you mean {near[0]!r}?)" if near else ""
    raise TarnError(
        f"{where}: {name!r} is not a key, mouse button (mouse:left) or gamepad button "
        f"(gamepad:a){hint}"
    )


@dataclass(frozen=True)
class AxisSpec:
    """An axis: keys that push it to -1 and to +1, and gamepad sticks that set it."""

    negative: tuple[str, ...] = ()
    positive: tuple[str, ...] = ()
    gamepad: tuple[str, ...] = ()
    dead_zone: float = DEFAULT_DEAD_ZONE


@dataclass
class InputMap:
    """Actions (each bound to key names) and axes, looked up by key as events arrive."""

    actions: dict[str, tuple[str, ...]] = field(default_factory=dict)
    axes: dict[str, AxisSpec] = field(default_factory=dict)
    _by_key: dict[str, tuple[str, ...]] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        by_key: dict[str, list[str]] = {}
        for action, names in self.actions.items():
            for name in names:
                for concrete in expand(name):
                    by_key.setdefault(concrete, []).append(action)
        self._by_key = {k: tuple(v) for k, v in by_key.items()}

    @classmethod
    def default(cls) -> InputMap:
        """The camera's actions on WASD, the arrows, Space, C and Shift."""
        return cls(dict(DEFAULT_ACTIONS))

    def actions_for(self, key: str) -> tuple[str, ...]:
        return self._by_key.get(key, ())

    def keys_for(self, action: str) -> set[str]:
        return {c for n in self.actions.get(action, ()) for c in expand(n)}

    def with_bindings(
        self, actions: Mapping[str, Iterable[str]], axes: Mapping[str, AxisSpec] | None = None
    ) -> InputMap:
        """These bindings with ``actions`` and ``axes`` replacing the ones they name."""
        merged = dict(self.actions)
        merged.update({name: tuple(keys) for name, keys in actions.items()})
        return InputMap(merged, {**self.axes, **(axes or {})})


def parse_bindings(table: Any, where: str = "[input]", base: InputMap | None = None) -> InputMap:
    """A scene's ``[input]`` table over ``base`` (the defaults, and what plugins bind).

    ``jump = ["space", "gamepad:a"]`` binds an action (one name or a list);
    ``turn = { axis = ["a", "d"], gamepad = "gamepad:leftx", dead_zone = 0.2 }`` an axis,
    its ``axis`` pair being the negative then the positive key (each a name or a list).
    """
    if not isinstance(table, Mapping):
        raise TarnError(f"{where}: expected a table of actions, not {table!r}")
    actions: dict[str, tuple[str, ...]] = {}
    axes: dict[str, AxisSpec] = {}
    for name, value in table.items():
        here = f"{where} {name}"
        if isinstance(value, Mapping):
            axes[name] = _axis(value, here)
        else:
            names = [value] if isinstance(value, str) else value
            if not isinstance(names, list) or not names:
                raise TarnError(f"{here}: expected a key name or a list of them, not {value!r}")
            actions[name] = tuple(check_name(n, here) for n in names)
    return (base or InputMap.default()).with_bindings(actions, axes)


def plugin_bindings(systems: Iterable[type], base: InputMap | None = None) -> InputMap:
    """``base`` with the actions installed systems bind by default (a system's
    ``bindings = {"jump": ["space"]}``); a scene's ``[input]`` then overrides them."""
    bindings = base or InputMap.default()
    for cls in systems:
        table = getattr(cls, "bindings", None)
        if isinstance(table, Mapping) and table:
            bindings = parse_bindings(table, f"{cls.__name__}.bindings", bindings)
    return bindings


def _axis(table: Mapping[str, Any], where: str) -> AxisSpec:
    unknown = set(table) - {"axis", "gamepad", "dead_zone"}
    if unknown:
        raise TarnError(f"{where}: unknown axis keys {sorted(unknown)} (axis, gamepad, dead_zone)")
    pair = table.get("axis", [[], []])
    if not isinstance(pair, list) or len(pair) != 2:
        raise TarnError(f"{where}.axis: expected [negative, positive] keys, not {pair!r}")
    sides = [[side] if isinstance(side, str) else side for side in pair]
    if not all(isinstance(side, list) for side in sides):
        raise TarnError(f"{where}.axis: each side is a key name or a list of them")
    negative, positive = (tuple(check_name(n, where) for n in side) for side in sides)
    sticks = table.get("gamepad", [])
    sticks = [sticks] if isinstance(sticks, str) else sticks
    if not isinstance(sticks, list) or not all(s in GAMEPAD_AXES for s in sticks):
        raise TarnError(f"{where}.gamepad: expected one of {', '.join(sorted(GAMEPAD_AXES))}")
    dead = table.get("dead_zone", DEFAULT_DEAD_ZONE)
    if isinstance(dead, bool) or not isinstance(dead, int | float) or not 0 <= dead < 1:
        raise TarnError(f"{where}.dead_zone: expected a number from 0 up to 1, not {dead!r}")
    expanded = (
        tuple(c for n in negative for c in expand(n)),
        tuple(c for n in positive for c in expand(n)),
    )
    return AxisSpec(expanded[0], expanded[1], tuple(sticks), float(dead))
