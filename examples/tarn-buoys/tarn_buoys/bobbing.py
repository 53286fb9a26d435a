"""BobbingSystem: buoys ride the water with scene time.

A pure function of ``clock.time`` (never a sum of ``clock.dt``): a still rendered with
``--time T`` shows each buoy exactly where a playing game shows it at T. All buoys are
placed in one numpy pass, whatever their number.
"""

from __future__ import annotations

import esper
import numpy as np

from engine.clock import SceneClock
from engine.components import Transform, Water
from tarn_buoys.components import Buoy

TAU = 2.0 * np.pi


class BobbingSystem(esper.Processor):
    """Set each buoy's height and roll from the water under it and the scene time."""

    requires = ("buoy",)  # runs in the scenes that have buoys, and in no other
    after = ("water_flow",)  # only a tie: the water's texture moves first, as in a frame
    priority = 0

    def process(self, clock: SceneClock) -> None:  # type: ignore[override]
        buoys = esper.get_components(Transform, Buoy)
        if not buoys:
            return
        transforms = [t for _, (t, _) in buoys]
        specs = [b for _, (_, b) in buoys]
        for transform, buoy in zip(transforms, specs, strict=True):
            if buoy.rest is None:
                buoy.rest = float(transform.position[1])
        xz = np.array([[t.position[0], t.position[2]] for t in transforms], dtype=np.float64)
        surface = water_heights(xz, [w for _, w in esper.get_components(Transform, Water)])
        rest = np.array([b.rest for b in specs], dtype=np.float64)
        draft = np.array([b.draft for b in specs], dtype=np.float64)
        amplitude = np.array([b.amplitude for b in specs], dtype=np.float64)
        angle = TAU * (clock.time / np.array([b.period for b in specs]) + [b.phase for b in specs])
        tilt = np.array([b.tilt for b in specs], dtype=np.float64)
        height = np.where(np.isnan(surface), rest, surface - draft) + amplitude * np.sin(angle)
        roll = tilt * np.cos(angle)  # leaning most as it passes the middle of its rise
        pitch = 0.6 * tilt * np.sin(angle + 1.3)
        for i, transform in enumerate(transforms):
            transform.position[1] = height[i]  # in place: the transform store sees it
            transform.rotation[0] = pitch[i]
            transform.rotation[2] = roll[i]


def water_heights(xz: np.ndarray, waters: list[tuple[Transform, Water]]) -> np.ndarray:
    """The height of the highest flat water plane over each (x, z); NaN where none is.

    A water entity is a quad (-1..1 in x and y) placed by its transform: its corners'
    extent in x and z, at their mean height.
    """
    best = np.full(xz.shape[0], np.nan)
    corners = np.array([[-1, -1, 0, 1], [1, -1, 0, 1], [1, 1, 0, 1], [-1, 1, 0, 1]], float)
    for transform, _water in waters:
        world = corners @ np.asarray(transform.matrix(), dtype=np.float64).T
        low, high = world[:, [0, 2]].min(axis=0), world[:, [0, 2]].max(axis=0)
        inside = np.all((xz >= low) & (xz <= high), axis=1)
        level = float(world[:, 1].mean())
        best = np.where(inside & ~(best >= level), level, best)
    return best
