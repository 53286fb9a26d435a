"""A bounding-box tree over many items, built and walked in bulk with numpy.

Items (triangles, heightmap cells, entities) are sorted along a Morton curve through
their box centres and grouped ``BRANCH`` at a time; each group's box bounds its items,
each parent's its ``BRANCH`` children, up to a top level of at most ``BRANCH`` nodes.
A walk keeps (ray, node) pairs one level at a time, so a batch of rays costs a few numpy
operations a level and only the nodes a ray passes through are ever tested: the cost
grows with what lies along the rays, not with how many items are elsewhere.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

BRANCH = 16  # children a node; 16**4 = 65,536 cells of a 257 x 257 heightmap in 4 levels
_BITS = 10  # Morton code bits an axis (30 in all)
_TINY = 1e-30  # what a zero direction component becomes, so 1/d stays finite


def safe_inverse(directions: np.ndarray) -> np.ndarray:
    """``1 / d`` per component, a zero component taken as a tiny positive one.

    A slab test multiplies by the inverse; with a true zero, ``0 * inf`` would be NaN for a
    ray lying in a box's face plane.
    """
    d = np.where(np.abs(directions) < _TINY, _TINY, directions)
    return 1.0 / d


@dataclass(frozen=True)
class Rays:
    """A batch of rays as columns (3, n): one contiguous array an axis gathers fastest."""

    origins: np.ndarray
    inverse: np.ndarray  # safe_inverse of the directions
    t_max: np.ndarray  # (n,)

    @classmethod
    def of(cls, origins: np.ndarray, directions: np.ndarray, t_max: np.ndarray) -> Rays:
        return cls(
            np.ascontiguousarray(origins.T),
            np.ascontiguousarray(safe_inverse(directions).T),
            np.asarray(t_max, dtype=np.float64),
        )


def slab_pairs(
    rays: Rays, which: np.ndarray, lows: np.ndarray, highs: np.ndarray, boxes: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Whether ray ``which[k]`` crosses box ``boxes[k]`` within its ``t_max``, and where it
    enters (0 for a ray starting inside). Boxes are columns too: ``lows`` is (3, m).

    Axis by axis on flat arrays: numpy's reductions over a short last axis cost several
    times the arithmetic, and gathering one column at a time is what keeps this cheap.
    """
    near = np.zeros(which.size)
    far = rays.t_max[which]
    for axis in range(3):
        origin = rays.origins[axis][which]
        inverse = rays.inverse[axis][which]
        t1 = (lows[axis][boxes] - origin) * inverse
        t2 = (highs[axis][boxes] - origin) * inverse
        np.maximum(near, np.minimum(t1, t2), out=near)
        np.minimum(far, np.maximum(t1, t2), out=far)
    return far >= near, near


def all_pairs(
    rays: Rays, lows: np.ndarray, highs: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every ray against every box (columns, (3, m)): for few boxes, cheaper than a tree."""
    count = lows.shape[1]
    which = np.repeat(np.arange(rays.t_max.size), count)
    boxes = np.tile(np.arange(count), rays.t_max.size)
    hit, near = slab_pairs(rays, which, lows, highs, boxes)
    return which[hit], boxes[hit], near[hit]


def morton_order(centres: np.ndarray) -> np.ndarray:
    """Item indices sorted along a Z-order curve through ``centres`` (n, 3)."""
    low = centres.min(axis=0)
    span = np.maximum(centres.max(axis=0) - low, 1e-30)
    cells = ((centres - low) / span * ((1 << _BITS) - 1)).astype(np.uint64)
    code = np.zeros(len(centres), dtype=np.uint64)
    for axis in range(3):
        spread = _spread_bits(cells[:, axis])
        code |= spread << np.uint64(axis)
    return np.argsort(code, kind="stable")


def grid_order(rows: int, cols: int) -> np.ndarray:
    """Cells of a rows x cols grid (row-major numbers) along a 2D Z-order curve, so each
    group of 16 is a 4 x 4 block: a heightmap's boxes then nest as a quadtree's would."""
    i, j = np.divmod(np.arange(rows * cols, dtype=np.uint64), np.uint64(cols))
    code = np.zeros(rows * cols, dtype=np.uint64)
    for bit in range(32):
        b = np.uint64(bit)
        code |= ((j >> b) & np.uint64(1)) << np.uint64(2 * bit)
        code |= ((i >> b) & np.uint64(1)) << np.uint64(2 * bit + 1)
    return np.argsort(code, kind="stable")


def _spread_bits(v: np.ndarray) -> np.ndarray:
    """Put two zero bits between each of the low 10 bits (the classic magic numbers)."""
    v = v & np.uint64(0x3FF)
    v = (v | (v << np.uint64(16))) & np.uint64(0x030000FF)
    v = (v | (v << np.uint64(8))) & np.uint64(0x0300F00F)
    v = (v | (v << np.uint64(4))) & np.uint64(0x030C30C3)
    return (v | (v << np.uint64(2))) & np.uint64(0x09249249)


@dataclass(frozen=True)
class BoxTree:
    """Boxes over items in Morton order; ``levels[0]`` is the top, ``levels[-1]`` the groups.

    ``order[k]`` is the item at leaf position ``k``; group ``g`` holds positions
    ``g * BRANCH`` up to ``(g + 1) * BRANCH`` (fewer in the last group). Boxes are stored
    as columns, (3, n) lows and highs.
    """

    order: np.ndarray
    levels: tuple[tuple[np.ndarray, np.ndarray], ...]  # (lows, highs) per level, top first
    item_lows: np.ndarray  # each item's own box, in leaf order (padded like the levels)
    item_highs: np.ndarray

    @classmethod
    def build(cls, lows: np.ndarray, highs: np.ndarray, order: np.ndarray | None = None) -> BoxTree:
        """A tree over (n, 3) item boxes, grouped in ``order`` (default: 3D Morton order)."""
        lows = np.asarray(lows, dtype=np.float64).reshape(-1, 3)
        highs = np.asarray(highs, dtype=np.float64).reshape(-1, 3)
        if lows.shape[0] == 0:
            raise ValueError("a box tree needs at least one item")
        if order is None:
            order = morton_order((lows + highs) / 2.0)
        # Padded a little so a ray lying in a face plane, or grazing an edge, still enters.
        pad = 1e-9 * (np.abs(lows).max() + np.abs(highs).max() + 1.0)
        item_lows, item_highs = lows[order] - pad, highs[order] + pad
        level_lows, level_highs = item_lows, item_highs
        levels = []
        while True:
            starts = np.arange(0, len(level_lows), BRANCH)
            level_lows = np.minimum.reduceat(level_lows, starts, axis=0)
            level_highs = np.maximum.reduceat(level_highs, starts, axis=0)
            levels.append((_columns(level_lows), _columns(level_highs)))
            if len(level_lows) <= BRANCH:
                break
        return cls(order, tuple(reversed(levels)), _columns(item_lows), _columns(item_highs))

    @property
    def count(self) -> int:
        return int(self.order.shape[0])

    def candidates(self, rays: Rays) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(ray, item, entry)`` for every item box a ray crosses within its ``t_max``;
        ``entry`` is the distance at which the ray enters the item's box."""
        lows, highs = self.levels[0]
        which, nodes, _ = all_pairs(rays, lows, highs)
        for depth in range(1, len(self.levels)):
            which, nodes = _children(which, nodes, self.levels[depth][0].shape[1])
            lows, highs = self.levels[depth]
            hit, _ = slab_pairs(rays, which, lows, highs, nodes)
            which, nodes = which[hit], nodes[hit]
        which, positions = _children(which, nodes, self.count)
        hit, near = slab_pairs(rays, which, self.item_lows, self.item_highs, positions)
        return which[hit], self.order[positions[hit]], near[hit]


def _columns(boxes: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(boxes.T)


def _children(rays: np.ndarray, nodes: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Every (ray, child) pair under the (ray, node) pairs, children past ``count`` left out."""
    children = (nodes[:, None] * BRANCH + np.arange(BRANCH)).reshape(-1)
    rays = np.repeat(rays, BRANCH)
    inside = children < count
    return rays[inside], children[inside]
