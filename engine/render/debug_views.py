"""Debug views: how people find out why a mesh looks wrong (F4, ``render --debug-view``).

A debug view is a frame setting, applied once for every mesh pass: a pass asks the frame
which program to draw a material with (:meth:`Frame.shading_program`), and in a debug
view the answer keeps the material's own vertex stage and swaps in a debug fragment
stage from ``shaders/debug/`` (the program ``lit@debug/normals``: ``lit.vert`` with
``debug/normals.frag``). Every surface vertex stage writes the same varyings
(``include/surface_io.vert.glsl``), so one debug fragment serves them all, built-in or
plugin. The wireframe view draws scene geometry as lines; the light-radii view draws
each light's reach as circles over the lit picture (``LightRadiiPass``), the colliders
view every collider's outline (``ColliderWireframesPass``); the shadow-cascades
view tints each surface by the sun's cascade it falls in (red, green, blue, yellow, blended
where two meet) and darkens what is in shadow.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

# In the order F4 cycles through them.
DEBUG_VIEWS: tuple[str, ...] = (
    "lit",
    "wireframe",
    "normals",
    "depth",
    "uv",
    "light_radii",
    "shadow_cascades",
    "colliders",
)

# The fragment stage each view draws mesh passes with (views not listed keep the shading).
DEBUG_FRAGMENTS: Mapping[str, str] = MappingProxyType(
    {
        "wireframe": "debug/flat",
        "normals": "debug/normals",
        "depth": "debug/depth",
        "uv": "debug/uv",
        "shadow_cascades": "debug/shadow_cascades",
    }
)

# Views whose fragment stage reads the sun's shadow maps (compiled with the sun's defines).
SUN_DEBUG_VIEWS: frozenset[str] = frozenset({"shadow_cascades"})

# Views in which the sky is not drawn: a plain background reads better behind them.
NO_SKY: frozenset[str] = frozenset(DEBUG_FRAGMENTS)


def next_view(view: str) -> str:
    """The view after ``view`` in F4's cycle."""
    index = DEBUG_VIEWS.index(view) if view in DEBUG_VIEWS else -1
    return DEBUG_VIEWS[(index + 1) % len(DEBUG_VIEWS)]


def check_view(view: str) -> str:
    if view not in DEBUG_VIEWS:
        raise ValueError(f"unknown debug view {view!r}; known: {', '.join(DEBUG_VIEWS)}")
    return view
