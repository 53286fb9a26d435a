"""Ground and water under points, for game systems: heights, normals, depths, bounds.

Vectorised: every query takes arrays of x and z (or plain floats) and answers in one
numpy pass over each terrain and water, NaN where there is none, so a game places a
thousand items on the hills as cheaply as one. The terrain's heights are the bilinear
surface of its heightmap (:mod:`engine.terrain_height`, the one the cameras walk on);
a water is its quad (-1..1 in x and y, placed by its transform) at its mean height.
"""

from __future__ import annotations

import numpy as np

from engine.components import Transform, Water
from engine.terrain_height import Ground, Heightmaps
from engine.world import World

Array = np.ndarray
_CORNERS = np.array([[-1, -1, 0, 1], [1, -1, 0, 1], [1, 1, 0, 1], [-1, 1, 0, 1]], np.float64)
_NORMAL_STEP = 0.5  # of a terrain cell: the central difference that gives a normal


class WorldGround:
    """The ground and water of one world; :meth:`refresh` once a frame keeps it current."""

    def __init__(self, world: World, heightmaps: Heightmaps) -> None:
        self.world = world
        self._terrain = Ground(heightmaps)
        self._stale = True

    def refresh(self) -> None:
        """A new frame: the terrains are looked at again on the first question asked
        (none asked, none read: a still or a game that never asks pays nothing)."""
        self._stale = True

    @property
    def terrain(self) -> Ground:
        if self._stale:
            self._stale = False
            self.world.activate()
            self._terrain.refresh()
        return self._terrain

    def height(self, x: Array | float, z: Array | float) -> Array:
        """The highest terrain's height at each (x, z); NaN off every terrain.

        One point (plain numbers) takes the cameras' scalar path, some 25 times cheaper
        than numpy's per-call overhead for a single value; the answer is the same."""
        if np.ndim(x) == 0 and np.ndim(z) == 0:
            one = self.terrain.height(float(x), float(z))
            return np.float64(np.nan if one is None else one)  # type: ignore[return-value]
        x, z = np.broadcast_arrays(np.asarray(x, np.float64), np.asarray(z, np.float64))
        best = np.full(x.shape, np.nan)
        for surface in self.terrain.surfaces:
            h = surface.height(x, z)
            best = np.where(np.isnan(best) | (h > best), h, best)
        return best

    def normal(self, x: Array | float, z: Array | float) -> Array:
        """Unit up-facing normals of the ground at each (x, z), shape (..., 3); NaN off it."""
        x, z = np.broadcast_arrays(np.asarray(x, np.float64), np.asarray(z, np.float64))
        step = self._step()
        dx = self.height(x + step, z) - self.height(x - step, z)
        dz = self.height(x, z + step) - self.height(x, z - step)
        n = np.stack([-dx, np.full(x.shape, 2.0 * step), -dz], axis=-1)
        return n / np.linalg.norm(n, axis=-1, keepdims=True)

    def water_level(self, x: Array | float, z: Array | float) -> Array:
        """The highest water surface over each (x, z); NaN where there is no water."""
        x, z = np.broadcast_arrays(np.asarray(x, np.float64), np.asarray(z, np.float64))
        best = np.full(x.shape, np.nan)
        for _, (transform, _water) in self.world.query(Transform, Water):
            corners = _CORNERS @ np.asarray(transform.matrix(), np.float64).T
            low, high = corners[:, [0, 2]].min(axis=0), corners[:, [0, 2]].max(axis=0)
            inside = (x >= low[0]) & (x <= high[0]) & (z >= low[1]) & (z <= high[1])
            level = float(corners[:, 1].mean())
            best = np.where(inside & ~(best >= level), level, best)
        return best

    def water_depth(self, x: Array | float, z: Array | float) -> Array:
        """How deep the water is over the ground at each (x, z): 0 on dry land, NaN off
        every terrain or where there is no water."""
        depth = self.water_level(x, z) - self.height(x, z)
        return np.where(np.isnan(depth), np.nan, np.maximum(depth, 0.0))

    def bounds(self) -> tuple[Array, Array] | None:
        """The (x, z) corners, low and high, of all terrains together; None without any."""
        lows, highs = [], []
        for surface in self.terrain.surfaces:
            rows, cols = surface.heights.shape
            g = np.vstack([surface.to_grid, [0.0, 0.0, 1.0]])
            to_world = np.linalg.inv(g)
            grid = np.array(
                [[0, 0, 1], [cols - 1, 0, 1], [0, rows - 1, 1], [cols - 1, rows - 1, 1]]
            )
            corners = (grid @ to_world.T)[:, :2]
            lows.append(corners.min(axis=0))
            highs.append(corners.max(axis=0))
        if not lows:
            return None
        return np.min(lows, axis=0), np.max(highs, axis=0)

    def _step(self) -> float:
        if not self.terrain.surfaces:
            return 1.0
        g = self.terrain.surfaces[0].to_grid
        return _NORMAL_STEP / max(float(np.hypot(g[0, 0], g[0, 1])), 1e-12)
