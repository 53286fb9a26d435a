"""How high the ground is under a point: bilinear in the heightmap a terrain was built from.

The heights array (``ResourceManager.heightmap``, ``images.load_heightmap``) is the one
source of truth: the mesh is built from it (sample (row i, column j) at ``(j * cell_size,
h * height_scale, i * cell_size)`` in the terrain's local space), and so is this surface,
whatever the mesh is cut into for drawing. Within a cell the drawn triangles and the
bilinear surface differ by at most ``|h00 + h11 - h01 - h10| / 4`` height steps, at the
cell's centre (1 step = 1.25 units on the demo terrain; under 0.25 steps in 99% of its
cells), which is why a camera keeps a clearance above it.

No GL here: the camera controller is a plain esper processor.
"""

from __future__ import annotations

import inspect
import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import esper
import numpy as np

from engine.components import Mesh, Terrain, Transform
from engine.errors import TarnError
from engine.resources import meshes

log = logging.getLogger(__name__)

Heightmaps = Callable[[str], np.ndarray]  # heightmap file -> heights (ResourceManager.heightmap)
_TILT = 1e-6  # local axes this far off world-vertical make the terrain tilted: no ground


def bilinear(heights: np.ndarray, cols: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Heights at fractional grid coordinates (column = x / cell, row = z / cell).

    Any array shapes that broadcast; NaN where a point lies outside the grid (so a
    caller can tell "off the terrain" from "low ground").
    """
    h = np.asarray(heights, dtype=np.float64)
    n_rows, n_cols = h.shape
    c = np.asarray(cols, dtype=np.float64)
    r = np.asarray(rows, dtype=np.float64)
    inside = (c >= 0.0) & (c <= n_cols - 1) & (r >= 0.0) & (r <= n_rows - 1)
    # The far edge belongs to the last cell, so an exact n-1 still has a right neighbour.
    j = np.clip(np.floor(np.where(inside, c, 0.0)), 0, n_cols - 2).astype(np.intp)
    i = np.clip(np.floor(np.where(inside, r, 0.0)), 0, n_rows - 2).astype(np.intp)
    fx = np.where(inside, c, 0.0) - j
    fz = np.where(inside, r, 0.0) - i
    top = h[i, j] * (1.0 - fx) + h[i, j + 1] * fx
    bottom = h[i + 1, j] * (1.0 - fx) + h[i + 1, j + 1] * fx
    return np.where(inside, top * (1.0 - fz) + bottom * fz, np.nan)


def heightmap_scale(params: dict[str, float]) -> tuple[float, float]:
    """``(cell_size, height_scale)`` of a heightmap mesh, defaults from its builder."""
    defaults = inspect.signature(meshes.heightmap).parameters
    cell = params.get("cell_size", defaults["cell_size"].default)
    scale = params.get("height_scale", defaults["height_scale"].default)
    return float(cell), float(scale)


@dataclass(frozen=True)
class TerrainSurface:
    """One terrain's heights placed in the world by its model matrix.

    Only matrices that keep the terrain level are supported (translation, scale, a turn
    about +Y); :meth:`from_terrain` returns None for a tilted one.
    """

    heights: np.ndarray
    to_grid: np.ndarray  # 2x3: (x, z, 1) in the world -> (column, row)
    height_scale: float  # world y per height step
    height_offset: float  # world y of height 0

    @classmethod
    def from_terrain(
        cls, heights: np.ndarray, cell_size: float, height_scale: float, model: np.ndarray
    ) -> TerrainSurface | None:
        m = np.asarray(model, dtype=np.float64)
        level = abs(m[1, 0]) < _TILT and abs(m[1, 2]) < _TILT  # local x, z stay horizontal
        upright = abs(m[0, 1]) < _TILT and abs(m[2, 1]) < _TILT and m[1, 1] > 0.0
        if not (level and upright) or heights.ndim != 2 or min(heights.shape) < 2:
            return None
        xz = np.array([[m[0, 0], m[0, 2]], [m[2, 0], m[2, 2]]])
        if abs(np.linalg.det(xz)) < 1e-12:
            return None
        inverse = np.linalg.inv(xz) / cell_size  # world (x, z) offset -> (column, row)
        origin = np.array([m[0, 3], m[2, 3]])
        to_grid = np.hstack([inverse, (-inverse @ origin)[:, None]])
        return cls(np.asarray(heights), to_grid, float(m[1, 1] * height_scale), float(m[1, 3]))

    def height(self, x: np.ndarray | float, z: np.ndarray | float) -> np.ndarray:
        """World height of the ground at world (x, z), for arrays of points; NaN off it."""
        x, z = np.asarray(x, dtype=np.float64), np.asarray(z, dtype=np.float64)
        g = self.to_grid
        cols = g[0, 0] * x + g[0, 1] * z + g[0, 2]
        rows = g[1, 0] * x + g[1, 1] * z + g[1, 2]
        return bilinear(self.heights, cols, rows) * self.height_scale + self.height_offset

    def height_at(self, x: float, z: float) -> float | None:
        """:meth:`height` for one point, in plain floats: the camera asks every frame.

        The same formula as :func:`bilinear`, some 25 times cheaper for one point than
        numpy's per-call overhead (``tools/bench_ground.py``); a test holds the two to the
        same answers.
        """
        g = self.to_grid
        col = float(g[0, 0]) * x + float(g[0, 1]) * z + float(g[0, 2])
        row = float(g[1, 0]) * x + float(g[1, 1]) * z + float(g[1, 2])
        n_rows, n_cols = self.heights.shape
        if not (0.0 <= col <= n_cols - 1 and 0.0 <= row <= n_rows - 1):
            return None
        j = min(int(col), n_cols - 2)
        i = min(int(row), n_rows - 2)
        fx, fz = col - j, row - i
        h = self.heights
        top = float(h[i, j]) * (1.0 - fx) + float(h[i, j + 1]) * fx
        bottom = float(h[i + 1, j]) * (1.0 - fx) + float(h[i + 1, j + 1]) * fx
        return (top * (1.0 - fz) + bottom * fz) * self.height_scale + self.height_offset


class Ground:
    """The highest terrain under a point, over every ``Terrain`` entity in the world.

    :meth:`refresh` (once a frame, with the world active) finds the terrains; a surface
    is rebuilt only when its mesh or transform changed. A heightmap that cannot be read
    is logged once and left out, never fatal: the camera then simply flies free.
    """

    def __init__(self, heightmaps: Heightmaps) -> None:
        self.heightmaps = heightmaps
        self.surfaces: list[TerrainSurface] = []
        # entity -> (what the surface was built from, the surface or None)
        self._cache: dict[int, tuple[tuple[Any, ...], TerrainSurface | None]] = {}
        self._reported: set[str] = set()

    def refresh(self) -> None:
        surfaces: list[TerrainSurface] = []
        seen: set[int] = set()
        for entity, (_, mesh, transform) in esper.get_components(Terrain, Mesh, Transform):
            if mesh.kind != "heightmap" or not mesh.source:
                continue
            seen.add(entity)
            # Transform.matrix() is a new array only when the transform changed, so its
            # identity tells; comparing a few fields beats formatting a key every frame.
            key = (mesh.source, dict(mesh.params), transform.matrix())
            cached = self._cache.get(entity)
            if cached is None or not _same(cached[0], key) or self._reloaded(cached):
                cached = self._build(mesh, transform, key)
                self._cache[entity] = cached
            if cached[1] is not None:
                surfaces.append(cached[1])
        for entity in set(self._cache) - seen:
            del self._cache[entity]
        self.surfaces = surfaces

    def _reloaded(self, cached: tuple[tuple[Any, ...], TerrainSurface | None]) -> bool:
        """Whether the heights a surface was built from were reloaded (a heightmap saved
        while playing): a dict look-up a frame; one that no longer loads keeps the ground."""
        key, surface = cached
        if surface is None:
            return False
        try:
            return self.heightmaps(str(key[0])) is not key[3]
        except TarnError:
            return False

    def _build(
        self, mesh: Mesh, transform: Transform, key: tuple[Any, ...]
    ) -> tuple[tuple[Any, ...], TerrainSurface | None]:
        """The cache entry for a terrain: its key, with the heights it was built from
        appended, and its surface."""
        source = str(mesh.source)
        try:
            heights = self.heightmaps(source)
        except TarnError as exc:
            if source not in self._reported:
                self._reported.add(source)
                log.warning("no ground for the camera from %s: %s", source, exc)
            return (*key, None), None
        return (*key, heights), self._surface(mesh, transform, heights)

    def _surface(
        self, mesh: Mesh, transform: Transform, heights: np.ndarray
    ) -> TerrainSurface | None:
        source = str(mesh.source)
        cell, scale = heightmap_scale(dict(mesh.params))
        surface = TerrainSurface.from_terrain(heights, cell, scale, transform.matrix())
        if surface is None and source not in self._reported:
            self._reported.add(source)
            log.warning("terrain %s is tilted: the camera does not follow its ground", source)
        return surface

    def height(self, x: float, z: float) -> float | None:
        """World height of the ground at (x, z), or None where no terrain is (one point)."""
        best: float | None = None
        for surface in self.surfaces:
            h = surface.height_at(x, z)
            if h is not None and (best is None or h > best):
                best = h
        return best


def _same(old: tuple[Any, ...], new: tuple[Any, ...]) -> bool:
    return old[0] == new[0] and old[1] == new[1] and old[2] is new[2]
