"""The game's three systems, on the frame context only (``ctx``): input, ground, commands,
events, sound and the HUD's text entities."""

from __future__ import annotations

import math
from dataclasses import dataclass

import esper
import numpy as np

from engine.components import Transform
from engine.gameplay import FrameContext
from tarn_collector.components import Pickup, Player


@dataclass
class Collected:
    """Sent when the player takes a pickup."""

    entity: int
    left: int


class RollSystem(esper.Processor):
    """Roll the player over the ground: ``move`` and ``turn`` are the scene's axes."""

    requires = ("player",)

    def process(self, ctx: FrameContext) -> None:
        for _, (transform, player) in ctx.world.query(Transform, Player):
            yaw = float(transform.rotation[1]) - ctx.input.axis("turn") * player.turn_speed * ctx.dt
            heading = math.radians(yaw)
            step = ctx.input.axis("move") * player.speed * ctx.dt
            x = float(transform.position[0]) - math.sin(heading) * step
            z = float(transform.position[2]) - math.cos(heading) * step
            ground = ctx.ground.height(x, z) if ctx.ground is not None else np.nan
            if np.isnan(ground):  # the map's edge: stay on it
                x, z = float(transform.position[0]), float(transform.position[2])
                ground = float(transform.position[1]) - player.radius
            transform.position = (x, float(ground) + player.radius, z)
            transform.rotation = (float(transform.rotation[0]) - step * 10.0, yaw, 0.0)


class CollectSystem(esper.Processor):
    """Float and spin the pickups; take those the player touches."""

    requires = ("pickup",)
    after = ("roll",)

    def process(self, ctx: FrameContext) -> None:
        pickups = ctx.world.query(Transform, Pickup)
        players = ctx.world.query(Transform, Player)
        if not pickups or not players:
            return
        where = np.array([t.position for _, (t, _) in pickups], np.float64)
        hover = np.array([p.hover for _, (_, p) in pickups])
        if ctx.ground is not None:  # every pickup placed in one vectorised look-up
            ground = ctx.ground.height(where[:, 0], where[:, 2])
            where[:, 1] = np.where(np.isnan(ground), where[:, 1], ground + hover)
        player = np.asarray(players[0][1][0].position, np.float64)
        reach = np.array([p.reach for _, (_, p) in pickups])
        taken = np.linalg.norm(where - player, axis=1) <= reach
        left = len(pickups) - int(taken.sum())
        for i, (entity, (transform, pickup)) in enumerate(pickups):
            if taken[i]:
                ctx.despawn(entity)
                ctx.send(Collected(entity, left))
                ctx.play_sound("sounds/pickup.wav", position=transform.position)
                continue
            transform.position = where[i]
            transform.rotation = (0.0, (ctx.time * pickup.spin) % 360.0, 0.0)


class ScoreboardSystem(esper.Processor):
    """Keep the score and the clock on the HUD; the win screen when nothing is left."""

    requires = ("player",)
    stage = "late_update"

    def __init__(self) -> None:
        super().__init__()
        self.score = 0
        self.won_at: float | None = None

    def process(self, ctx: FrameContext) -> None:
        for event in ctx.read(Collected):
            self.score += 1
            print(f"tarn-collector: score {self.score}, {event.left} left", flush=True)
            if event.left == 0 and self.won_at is None:
                self.won_at = ctx.time
                print(f"tarn-collector: won in {ctx.time:.1f} s", flush=True)
        shown = self.won_at if self.won_at is not None else ctx.time
        set_text(ctx, "score", f"Crates {self.score}")
        set_text(ctx, "clock", f"{shown:5.1f} s")
        if self.won_at is not None:
            set_text(ctx, "banner", f"You win! {self.won_at:.1f} s", visible=True)


def set_text(ctx: FrameContext, name: str, value: str, visible: bool | None = None) -> None:
    """Set a HUD text entity's string (and visibility), if the scene has it."""
    from engine.components import ScreenText

    entity = ctx.entity(name)
    text = ctx.world.try_component(entity, ScreenText) if entity is not None else None
    if text is None:
        return
    text.value = value
    if visible is not None:
        text.visible = visible
