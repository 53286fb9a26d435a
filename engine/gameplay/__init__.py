"""What a game's systems work with: the frame context, commands, events and stages.

Every system's ``process(ctx)`` receives one :class:`~engine.gameplay.context.FrameContext`
(it also reads as the old scene clock: ``ctx.time``, ``ctx.dt``), so a game reads input,
spawns prefabs, sends events and asks the world questions through one documented object.
"""

from engine.gameplay.commands import Commands, Spawned
from engine.gameplay.context import Clicked, FrameContext
from engine.gameplay.events import Events
from engine.gameplay.stages import STAGES

__all__ = ["STAGES", "Clicked", "Commands", "Events", "FrameContext", "Spawned"]
