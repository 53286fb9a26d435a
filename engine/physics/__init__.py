"""Colliders, triggers and a character controller, in numpy; rigid bodies through pybullet.

The scene says ``collider = {...}``, ``character = {...}`` and ``rigid_body = {...}``
(:mod:`engine.components`); the engine's physics systems (:mod:`.systems`) run them at
the end of ``fixed_update`` and send :mod:`.events` through ``ctx.events``.
"""

from __future__ import annotations

from engine.physics.events import (
    CollisionEnded,
    CollisionEvent,
    CollisionStarted,
    CollisionStay,
    TriggerEntered,
    TriggerEvent,
    TriggerExited,
    TriggerStayed,
)
from engine.physics.scene import PhysicsScene, physics_scene

__all__ = [
    "CollisionEnded",
    "CollisionEvent",
    "CollisionStarted",
    "CollisionStay",
    "PhysicsScene",
    "TriggerEntered",
    "TriggerEvent",
    "TriggerExited",
    "TriggerStayed",
    "physics_scene",
]
