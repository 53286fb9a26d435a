"""What a ray can hit in a mesh's own space: its triangles, or a heightmap's, with a tree.

A :class:`Geometry` is built once per mesh (:class:`GeometryCache`, keyed by
``Mesh.key()``) and shared by every entity drawing that mesh; it is rebuilt when the
data it came from is a new object (a model file hot-reloaded, a heightmap read again).
Built-in meshes (cube, sphere, quad) need nothing but their parameters; heightmap and
model meshes are read through a :class:`GeometrySource`, which the resource manager is.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from engine.components import Mesh
from engine.errors import TarnError
from engine.queries.boxtree import BoxTree, Rays, all_pairs, grid_order
from engine.queries.triangles import (
    PAIR_CHUNK,
    cross,
    nearest_per_ray,
    ray_triangles,
    strip_to_triangles,
)
from engine.resources import images, meshes
from engine.resources.finder import AssetFinder
from engine.resources.models import load_model
from engine.terrain_height import heightmap_scale

log = logging.getLogger(__name__)

BRUTE_FORCE_TRIANGLES = 32  # below this, every ray meets every triangle: no tree to walk


class GeometrySource(Protocol):
    """Where heightmap and model meshes come from (``ResourceManager`` is one)."""

    def heightmap(self, name: str) -> np.ndarray: ...

    def model(self, name: str) -> Any: ...


@dataclass
class LocalHits:
    """The nearest hit of each ray in a geometry's space; ``item`` -1 and ``t`` inf: none.

    ``normal`` is the hit triangle's face normal (not normalised), pointing to its
    counter-clockwise side; ``front`` says whether the ray came from that side.
    """

    t: np.ndarray
    item: np.ndarray
    normal: np.ndarray
    front: np.ndarray

    @classmethod
    def none(cls, count: int) -> LocalHits:
        return cls(
            np.full(count, np.inf),
            np.full(count, -1, dtype=np.int64),
            np.zeros((count, 3)),
            np.zeros(count, dtype=bool),
        )

    def take(self, other: LocalHits) -> None:
        """Keep, ray by ray, whichever of the two hits is nearer."""
        better = other.t < self.t
        self.t[better] = other.t[better]
        self.item[better] = other.item[better]
        self.normal[better] = other.normal[better]
        self.front[better] = other.front[better]


@dataclass(frozen=True)
class TriangleGeometry:
    """A mesh's triangles as ``v0`` and two edges each (float64), with a box tree if large."""

    v0: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    low: np.ndarray
    high: np.ndarray
    lows: np.ndarray  # each triangle's box, as columns (3, n)
    highs: np.ndarray
    tree: BoxTree | None

    @classmethod
    def from_mesh_data(cls, data: meshes.MeshData) -> TriangleGeometry | None:
        """The triangles a mesh draws; None for lines or a mesh with no triangles."""
        if data.primitive == "lines" or data.vertex_count < 3:
            return None
        indices = (
            np.arange(data.vertex_count) if data.indices is None else data.indices.astype(np.int64)
        )
        if data.primitive == "triangle_strip":
            tris = strip_to_triangles(indices)
        else:
            tris = indices[: len(indices) // 3 * 3].reshape(-1, 3)
        return cls.from_triangles(np.asarray(data.positions, dtype=np.float64)[tris])

    @classmethod
    def from_triangles(cls, corners: np.ndarray) -> TriangleGeometry | None:
        """From an (n, 3, 3) array: n triangles, three corners each, counter-clockwise."""
        corners = np.asarray(corners, dtype=np.float64).reshape(-1, 3, 3)
        if corners.shape[0] == 0:
            return None
        v0 = corners[:, 0]
        lows, highs = corners.min(axis=1), corners.max(axis=1)
        tree = BoxTree.build(lows, highs) if len(corners) > BRUTE_FORCE_TRIANGLES else None
        low, high = lows.min(axis=0), highs.max(axis=0)
        e1, e2 = corners[:, 1] - v0, corners[:, 2] - v0
        lows, highs = np.ascontiguousarray(lows.T), np.ascontiguousarray(highs.T)
        return cls(v0, e1, e2, low, high, lows, highs, tree)

    @property
    def count(self) -> int:
        return int(self.v0.shape[0])

    def intersect(
        self, origins: np.ndarray, directions: np.ndarray, t_max: np.ndarray, back_faces: bool
    ) -> LocalHits:
        batch = Rays.of(origins, directions, t_max)
        if self.tree is None:
            rays, items, entry = all_pairs(batch, self.lows, self.highs)
        else:
            rays, items, entry = self.tree.candidates(batch)

        def test(r: np.ndarray, k: np.ndarray, limit: np.ndarray) -> LocalHits:
            return triangle_pairs(origins[r], directions[r], limit, back_faces, self._corners, k)

        return nearest_in_waves(rays, items, entry, len(origins), t_max, test)[0]

    def _corners(self, items: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.v0[items], self.e1[items], self.e2[items]


@dataclass(frozen=True)
class HeightfieldGeometry:
    """A heightmap mesh's triangles, made on the fly from its heights: two per grid cell.

    Corners are computed as :func:`engine.resources.meshes.heightmap` lays the vertices
    (in float32, then widened), split along the same diagonal as its indices, so a hit
    lies on the very triangles the terrain draws. Items are ``2 * cell + k``, cells in
    row-major order; the tree holds one box per cell (its four corners' height range).
    """

    heights: np.ndarray  # (rows, cols) mesh units, float32 as drawn
    cell_size: float
    vertices: np.ndarray  # (rows * cols, 3) float64: the drawn float32 positions, widened
    low: np.ndarray
    high: np.ndarray
    tree: BoxTree

    @classmethod
    def from_heights(
        cls, heights: np.ndarray, cell_size: float, height_scale: float
    ) -> HeightfieldGeometry:
        h = np.asarray(heights, dtype=np.float32) * np.float32(height_scale)
        rows, cols = h.shape
        if rows < 2 or cols < 2:
            raise TarnError(f"a heightmap needs at least 2 x 2 samples, got {rows} x {cols}")
        cell = float(np.float32(cell_size))
        corners = np.stack([h[:-1, :-1], h[1:, :-1], h[1:, 1:], h[:-1, 1:]])
        low_y = corners.min(axis=0).reshape(-1).astype(np.float64)
        high_y = corners.max(axis=0).reshape(-1).astype(np.float64)
        i, j = np.divmod(np.arange((rows - 1) * (cols - 1)), cols - 1)
        lows = np.stack([j * cell, low_y, i * cell], axis=1)
        highs = np.stack([(j + 1) * cell, high_y, (i + 1) * cell], axis=1)
        tree = BoxTree.build(lows, highs, grid_order(rows - 1, cols - 1))
        low = np.array([0.0, float(h.min()), 0.0])
        high = np.array([(cols - 1) * cell, float(h.max()), (rows - 1) * cell])
        # As meshes.heightmap lays them: float32 products, so the very drawn positions.
        vertices = np.empty((rows, cols, 3), dtype=np.float32)
        vertices[..., 0] = np.arange(cols, dtype=np.float32)[None, :] * np.float32(cell_size)
        vertices[..., 1] = h
        vertices[..., 2] = np.arange(rows, dtype=np.float32)[:, None] * np.float32(cell_size)
        return cls(h, cell, vertices.reshape(-1, 3).astype(np.float64), low, high, tree)

    def intersect(
        self, origins: np.ndarray, directions: np.ndarray, t_max: np.ndarray, back_faces: bool
    ) -> LocalHits:
        rays, cells, entry = self.tree.candidates(Rays.of(origins, directions, t_max))

        def test(r: np.ndarray, k: np.ndarray, limit: np.ndarray) -> LocalHits:
            """Both triangles of each cell; the nearer one answers for the cell."""
            both = np.concatenate([r, r])
            hits = triangle_pairs(
                origins[both],
                directions[both],
                np.concatenate([limit, limit]),
                back_faces,
                self._corners,
                np.concatenate([2 * k, 2 * k + 1]),
            )
            first, second = _halves(hits)
            first.take(second)
            return first

        return nearest_in_waves(rays, cells, entry, len(origins), t_max, test)[0]

    def _corners(self, items: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Triangle ``2c`` is (i,j), (i+1,j), (i+1,j+1); ``2c+1`` is (i+1,j+1), (i,j+1), (i,j)."""
        cols = self.heights.shape[1]
        cell, second = np.divmod(items, 2)
        i, j = np.divmod(cell, cols - 1)
        a = i * cols + j  # vertex (i, j); the others are a step down (+cols) or across (+1)
        v0 = np.where(second == 0, a, a + cols + 1)
        v1 = np.where(second == 0, a + cols, a + 1)
        v2 = np.where(second == 0, a + cols + 1, a)
        p0 = self.vertices[v0]
        return p0, self.vertices[v1] - p0, self.vertices[v2] - p0


def _halves(hits: LocalHits) -> tuple[LocalHits, LocalHits]:
    half = len(hits.t) // 2
    first = LocalHits(hits.t[:half], hits.item[:half], hits.normal[:half], hits.front[:half])
    second = LocalHits(hits.t[half:], hits.item[half:], hits.normal[half:], hits.front[half:])
    return first, second


Geometry = TriangleGeometry | HeightfieldGeometry


PairTest = Callable[[np.ndarray, np.ndarray, np.ndarray], LocalHits]
FIRST_WAVE = 2  # boxes per ray in the first wave; each next wave takes four times more
WAVE_GROWTH = 4


def nearest_in_waves(
    rays: np.ndarray,
    items: np.ndarray,
    entry: np.ndarray,
    count: int,
    t_max: np.ndarray,
    test: PairTest,
) -> tuple[LocalHits, np.ndarray]:
    """The nearest hit of each ray over its (ray, item) pairs, nearest boxes first.

    Pairs are tested in waves by the rank of their box's ``entry`` distance along their
    ray; a box entered beyond the best hit found so far is never tested. So a ray over a
    field of 100,000 cubes, or across a whole terrain, pays for the few boxes around its
    first hit, not for every box it would have crossed. ``test(rays, items, t_max)``
    gives one :class:`LocalHits` row per pair. Returns the hits per ray and which item won.
    """
    best = LocalHits.none(count)
    bound = np.array(t_max, dtype=np.float64)  # the hit to beat, ray by ray
    winner = np.full(count, -1, dtype=np.int64)
    if rays.size == 0:
        return best, winner
    order = np.lexsort((entry, rays))
    rays, items, entry = rays[order], items[order], entry[order]
    new_ray = np.ones(rays.size, dtype=bool)
    new_ray[1:] = rays[1:] != rays[:-1]
    starts = np.flatnonzero(new_ray)
    rank = np.arange(rays.size) - np.repeat(starts, np.diff(np.append(starts, rays.size)))
    low, high, top = 0, FIRST_WAVE, int(rank.max())
    while low <= top:
        pick = np.flatnonzero((rank >= low) & (rank < high) & (entry <= bound[rays]))
        low, high = high, high * WAVE_GROWTH
        if pick.size == 0:
            continue
        r, k = rays[pick], items[pick]
        hits = test(r, k, bound[r])
        t, index = nearest_per_ray(r, hits.t, count)
        won = np.flatnonzero((index >= 0) & (t < best.t))
        p = index[won]
        bound[won] = best.t[won] = t[won]
        best.item[won] = hits.item[p]
        best.normal[won] = hits.normal[p]
        best.front[won] = hits.front[p]
        winner[won] = k[p]
    return best, winner
    order = np.lexsort((entry, rays))
    rays, items, entry = rays[order], items[order], entry[order]
    new_ray = np.ones(rays.size, dtype=bool)
    new_ray[1:] = rays[1:] != rays[:-1]
    starts = np.flatnonzero(new_ray)
    rank = np.arange(rays.size) - np.repeat(starts, np.diff(np.append(starts, rays.size)))
    low, high, top = 0, FIRST_WAVE, int(rank.max())
    while low <= top:
        pick = np.flatnonzero((rank >= low) & (rank < high) & (entry <= best.t[rays]))
        low, high = high, high * WAVE_GROWTH
        if pick.size == 0:
            continue
        r, k = rays[pick], items[pick]
        hits = test(r, k, best.t[r])
        t, index = nearest_per_ray(r, hits.t, count)
        won = np.flatnonzero((index >= 0) & ((t < best.t) | ((winner < 0) & (t <= best.t))))
        p = index[won]
        best.t[won] = t[won]
        best.item[won] = hits.item[p]
        best.normal[won] = hits.normal[p]
        best.front[won] = hits.front[p]
        winner[won] = k[p]
    return best, winner


def triangle_pairs(
    origins: np.ndarray,
    directions: np.ndarray,
    t_max: np.ndarray,
    back_faces: bool,
    corners: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]],
    triangles: np.ndarray,
) -> LocalHits:
    """One :class:`LocalHits` row per (ray, triangle) pair, row for row."""
    count = len(triangles)
    out = LocalHits.none(count)
    for start in range(0, count, PAIR_CHUNK):
        part = slice(start, start + PAIR_CHUNK)
        v0, e1, e2 = corners(triangles[part])
        hits = ray_triangles(origins[part], directions[part], v0, e1, e2, t_max[part], back_faces)
        out.t[part] = hits.t
        out.item[part] = triangles[part]
        out.normal[part] = cross(e1, e2)
        out.front[part] = hits.front
    return out


class FileGeometry:
    """A :class:`GeometrySource` straight from asset files, for code with no GL context
    (tools, tests, a server); each file is read once."""

    def __init__(self, finder: AssetFinder) -> None:
        self.finder = finder
        self._heightmaps: dict[str, np.ndarray] = {}
        self._models: dict[str, Any] = {}

    def heightmap(self, name: str) -> np.ndarray:
        if name not in self._heightmaps:
            self._heightmaps[name] = images.load_heightmap(self.finder.find(name))
        return self._heightmaps[name]

    def model(self, name: str) -> Any:
        if name not in self._models:
            self._models[name] = load_model(self.finder, name)
        return self._models[name]


class GeometryCache:
    """Each mesh's geometry, built on first use and rebuilt when its data is a new object."""

    def __init__(self) -> None:
        self._built: dict[str, tuple[object, Geometry | None]] = {}
        self._reported: set[str] = set()

    def get(self, mesh: Mesh, source: GeometrySource | None) -> Geometry | None:
        """The geometry of ``mesh``, or None when it draws no triangles or cannot be read
        (which is logged once per mesh, never raised: a ray simply passes through it)."""
        key = mesh_key(mesh)
        cached = self._built.get(key)
        try:
            origin = _origin(mesh, source)
        except (TarnError, OSError, ValueError) as exc:
            if key not in self._reported:
                self._reported.add(key)
                log.warning("rays pass through mesh %s: %s", key, exc)
            return None if cached is None else cached[1]
        if cached is not None and cached[0] is origin:
            return cached[1]
        geometry = _build(mesh, origin)
        self._built[key] = (origin, geometry)
        return geometry

    def __len__(self) -> int:
        return len(self._built)


def mesh_key(mesh: Mesh) -> str:
    """``mesh.key()``, cached in the component as the passes cache it (assignment clears it)."""
    cached = mesh.__dict__.get("_key")
    if cached is None:
        cached = mesh.__dict__["_key"] = mesh.key()
    return str(cached)


def _origin(mesh: Mesh, source: GeometrySource | None) -> object:
    """What a mesh's geometry is made from: a source object for files, else its key."""
    if mesh.kind not in ("heightmap", "model"):
        return mesh_key(mesh)
    if not mesh.source:
        raise TarnError(f"a {mesh.kind} mesh needs a source file")
    if source is None:
        raise TarnError("no geometry source given (pass geometry=the ResourceManager)")
    if mesh.kind == "heightmap":
        return source.heightmap(mesh.source)
    primitives = source.model(mesh.source).primitives
    index = int(mesh.params.get("primitive", 0))
    if not 0 <= index < len(primitives):
        raise TarnError(f"model {mesh.source!r} has no primitive numbered {index}")
    return primitives[index].mesh


def _build(mesh: Mesh, origin: object) -> Geometry | None:
    params = dict(mesh.params)
    if mesh.kind == "heightmap":
        assert isinstance(origin, np.ndarray)
        cell, scale = heightmap_scale(params)
        return HeightfieldGeometry.from_heights(origin, cell, scale)
    if mesh.kind == "model":
        assert isinstance(origin, meshes.MeshData)
        return TriangleGeometry.from_mesh_data(origin)
    if mesh.kind == "cube":
        return TriangleGeometry.from_mesh_data(meshes.cube())
    if mesh.kind == "quad":
        return TriangleGeometry.from_mesh_data(meshes.quad())
    if mesh.kind == "sphere":
        data = meshes.sphere(int(params.get("segments", 48)), int(params.get("rings", 24)))
        return TriangleGeometry.from_mesh_data(data)
    return None  # lines (the light-radii circles) or a kind rays know nothing of
