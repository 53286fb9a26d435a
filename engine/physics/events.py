"""What the collision system tells a game, through ``ctx.events`` (``ctx.read(...)``).

Two solid colliders that touch give :class:`CollisionStarted` on the step they first
touch, :class:`CollisionStay` on every step after that they still do, and
:class:`CollisionEnded` on the first step they no longer do (or one of them went).
A pair with a trigger gives the ``Trigger`` events instead, the trigger first. Pairs are
reported once either collider has moved (or was spawned) since the scene loaded: props
placed touching each other in a level say nothing. ``ctx.read(CollisionEvent)`` or
``ctx.read(TriggerEvent)`` reads all three of a kind.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def _up() -> np.ndarray:
    return np.array([0.0, 1.0, 0.0])


@dataclass(frozen=True)
class CollisionEvent:
    """Something happened between two solid colliders' entities."""

    entity: int
    other: int


@dataclass(frozen=True)
class CollisionStarted(CollisionEvent):
    """Two solid colliders began to touch; ``normal`` points from ``entity`` to ``other``
    and ``depth`` is how far they overlap along it."""

    normal: np.ndarray = field(default_factory=_up)
    depth: float = 0.0


@dataclass(frozen=True)
class CollisionStay(CollisionEvent):
    """Two solid colliders still touch (``normal`` and ``depth`` as when they started)."""

    normal: np.ndarray = field(default_factory=_up)
    depth: float = 0.0


@dataclass(frozen=True)
class CollisionEnded(CollisionEvent):
    """Two solid colliders no longer touch (or one of them is gone)."""


@dataclass(frozen=True)
class TriggerEvent:
    """Something happened between a trigger and another collider's entity."""

    trigger: int
    other: int


@dataclass(frozen=True)
class TriggerEntered(TriggerEvent):
    """``other`` came into the trigger ``trigger``."""


@dataclass(frozen=True)
class TriggerStayed(TriggerEvent):
    """``other`` is still inside ``trigger``."""


@dataclass(frozen=True)
class TriggerExited(TriggerEvent):
    """``other`` left ``trigger`` (or one of them is gone)."""
