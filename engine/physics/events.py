"""What the collision system tells a game, through ``ctx.events`` (``ctx.read(...)``).

Two solid colliders that touch give :class:`CollisionStarted` on the step they first
touch, :class:`CollisionStay` on every step after that they still do, and
:class:`CollisionEnded` on the first step they no longer do (or one of them went).
A pair with a trigger gives the ``Trigger`` events instead, the trigger first. Pairs are
reported once either collider has moved (or was spawned) since the scene loaded: props
placed touching each other in a level say nothing.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class CollisionStarted:
    """Two solid colliders began to touch; ``normal`` points from ``entity`` to ``other``
    and ``depth`` is how far they overlap along it."""

    entity: int
    other: int
    normal: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0, 0.0]))
    depth: float = 0.0


@dataclass(frozen=True)
class CollisionStay(CollisionStarted):
    """Two solid colliders still touch."""


@dataclass(frozen=True)
class CollisionEnded:
    """Two solid colliders no longer touch (or one of them is gone)."""

    entity: int
    other: int


@dataclass(frozen=True)
class TriggerEntered:
    """``other`` came into the trigger ``trigger``."""

    trigger: int
    other: int


@dataclass(frozen=True)
class TriggerStayed(TriggerEntered):
    """``other`` is still inside ``trigger``."""


@dataclass(frozen=True)
class TriggerExited(TriggerEntered):
    """``other`` left ``trigger`` (or one of them is gone)."""
