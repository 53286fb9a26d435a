"""The game's scene tables: ``player`` and ``pickup``. The dataclasses are the schema."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

from engine.fields import Doc, Range


@dataclass
class Player:
    """The marble the player rolls: W/S along its heading, A/D to turn it."""

    speed: Annotated[float, Range(above=0.0), Doc("units a second")] = 60.0
    turn_speed: Annotated[float, Range(above=0.0), Doc("degrees a second")] = 120.0
    radius: Annotated[float, Range(above=0.0), Doc("it rests this far above the ground")] = 3.0


@dataclass
class Pickup:
    """Something to collect: it floats over the ground, spins, and is taken on touch."""

    reach: Annotated[float, Range(above=0.0), Doc("how near the player must come")] = 8.0
    hover: Annotated[float, Range(0.0, 1000.0), Doc("height over the ground")] = 4.0
    spin: Annotated[float, Range(-3600.0, 3600.0), Doc("degrees a second")] = 90.0
