"""Questions a game asks its world: what does this ray hit, what is under this pixel."""

from __future__ import annotations

from engine.queries.geometry import FileGeometry, GeometrySource
from engine.queries.picking import pick, pixel_ray
from engine.queries.raycast import Hit, RayHits, RayMask, entity_label, raycast, raycast_many

__all__ = [
    "FileGeometry",
    "GeometrySource",
    "Hit",
    "RayHits",
    "RayMask",
    "entity_label",
    "pick",
    "pixel_ray",
    "raycast",
    "raycast_many",
]
