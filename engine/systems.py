"""Logic systems (esper processors) that animate the scene from the scene clock."""

from __future__ import annotations

import esper

from engine import math3d
from engine.clock import SceneClock
from engine.components import Material, Water


class WaterFlowSystem(esper.Processor):
    """Set each water material's texture matrix from the scene time, so it flows.

    A pure function of time (not an accumulator), so a still rendered at ``--time T``
    is the same frame a playing game shows at T.
    """

    def process(self, clock: SceneClock) -> None:  # type: ignore[override]
        for _, (water, material) in esper.get_components(Water, Material):
            material.texture_matrix = math3d.texture_matrix(
                water.repeat, water.flow_degrees_per_second * clock.time
            )
