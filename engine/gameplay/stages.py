"""The stages of a frame's update, in order, and how a system says where it runs.

A system class sets ``stage`` (default ``"update"``) and, within its stage, ``after`` /
``before`` (other systems' entry-point names) and ``priority`` (higher first). The
engine keeps every system in esper's processor list, at a priority inside its stage's
band, so esper's own order is the frame's order; a processor added to the world by hand
joins the stage whose band holds its priority.

- ``input``: the engine turns models into parts; the fly and walk cameras move.
- ``fixed_update``: game logic that needs a fixed step, run 0..n times a frame with
  ``ctx.dt`` the scene's ``fixed_timestep``.
- ``update``: where a game's systems go by default (the water flows, boats sway).
- ``late_update``: after things moved: the follow camera.
- ``before_render``: the hierarchy resolves world transforms; sounds follow entities.

Commands (spawn, despawn, add or remove components) are applied after each stage.
"""

from __future__ import annotations

from engine.errors import PluginError

STAGES = ("input", "fixed_update", "update", "late_update", "before_render")
DEFAULT_STAGE = "update"
BAND = 10_000  # esper priorities a stage spans
_TOP = BAND * len(STAGES)


def stage_of_class(cls: type) -> str:
    """The stage a system class declares; a wrong one is a PluginError naming it."""
    stage = getattr(cls, "stage", DEFAULT_STAGE)
    if stage not in STAGES:
        raise PluginError(f"{cls.__name__}.stage is {stage!r}; expected one of {', '.join(STAGES)}")
    return str(stage)


def band_priority(stage: str, position: int) -> int:
    """esper priority of the ``position``-th system of ``stage`` (esper runs high first)."""
    index = STAGES.index(stage)
    return _TOP - index * BAND - 1 - position


def stage_of_priority(priority: int) -> str:
    """The stage whose band holds an esper priority (beyond either end: the nearest)."""
    index = (_TOP - 1 - priority) // BAND
    return STAGES[min(max(index, 0), len(STAGES) - 1)]
