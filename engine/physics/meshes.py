"""Which triangles of a mesh collider lie near a shape: the raycasts' box trees, walked
with boxes instead of rays.

A mesh collider uses the very geometry rays use (:mod:`engine.queries.geometry`: built
once per mesh, shared, rebuilt on reload): a query box is carried into the mesh's own
space, the tree's levels are walked a level at a time for all queries together, and the
triangles under the leaves it meets come back in world space.
"""

from __future__ import annotations

import numpy as np

from engine.queries.boxtree import BRANCH, BoxTree
from engine.queries.geometry import Geometry, HeightfieldGeometry, TriangleGeometry


def _overlap(
    lows: np.ndarray,
    highs: np.ndarray,
    which: np.ndarray,
    box_lows: np.ndarray,
    box_highs: np.ndarray,
    boxes: np.ndarray,
) -> np.ndarray:
    """Query ``which[k]`` (rows of (m, 3) arrays) against tree box ``boxes[k]`` (columns)."""
    ok = np.ones(which.size, dtype=bool)
    for axis in range(3):
        ok &= (lows[which, axis] <= box_highs[axis][boxes]) & (
            box_lows[axis][boxes] <= highs[which, axis]
        )
    return ok


def tree_overlaps(
    tree: BoxTree, lows: np.ndarray, highs: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(query, item) for every item box overlapping a query box ((m, 3) lows and highs)."""
    top_lows, top_highs = tree.levels[0]
    count = top_lows.shape[1]
    which = np.repeat(np.arange(len(lows)), count)
    nodes = np.tile(np.arange(count), len(lows))
    keep = _overlap(lows, highs, which, top_lows, top_highs, nodes)
    which, nodes = which[keep], nodes[keep]
    for depth in range(1, len(tree.levels) + 1):
        size = tree.levels[depth][0].shape[1] if depth < len(tree.levels) else tree.count
        children = (nodes[:, None] * BRANCH + np.arange(BRANCH)).reshape(-1)
        which = np.repeat(which, BRANCH)
        inside = children < size
        which, nodes = which[inside], children[inside]
        if depth < len(tree.levels):
            level_lows, level_highs = tree.levels[depth]
        else:
            level_lows, level_highs = tree.item_lows, tree.item_highs
        keep = _overlap(lows, highs, which, level_lows, level_highs, nodes)
        which, nodes = which[keep], nodes[keep]
    return which, tree.order[nodes]


def local_boxes(
    matrix: np.ndarray, lows: np.ndarray, highs: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World boxes carried into the spaces of (n, 3, 4) world matrices, as boxes there."""
    inverse = np.linalg.inv(matrix[:, :, :3])
    middle = np.einsum("nij,nj->ni", inverse, (lows + highs) / 2.0 - matrix[:, :, 3])
    half = np.einsum("nij,nj->ni", np.abs(inverse), (highs - lows) / 2.0)
    return middle - half, middle + half


def near_triangles(
    geometry: Geometry, matrix: np.ndarray, lows: np.ndarray, highs: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(query, v0, v1, v2) for triangles of ``geometry`` near each world query box, the
    corners in world space; ``matrix`` is (m, 3, 4), one world matrix per query."""
    local_lows, local_highs = local_boxes(matrix, lows, highs)
    if isinstance(geometry, HeightfieldGeometry):
        which, cells = tree_overlaps(geometry.tree, local_lows, local_highs)
        which = np.concatenate([which, which])
        items = np.concatenate([2 * cells, 2 * cells + 1])
        p0, e1, e2 = geometry._corners(items)
    else:
        assert isinstance(geometry, TriangleGeometry)
        if geometry.tree is not None:
            which, items = tree_overlaps(geometry.tree, local_lows, local_highs)
        else:
            which = np.repeat(np.arange(len(lows)), geometry.count)
            items = np.tile(np.arange(geometry.count), len(lows))
            keep = _overlap(local_lows, local_highs, which, geometry.lows, geometry.highs, items)
            which, items = which[keep], items[keep]
        p0, e1, e2 = geometry.v0[items], geometry.e1[items], geometry.e2[items]
    m = matrix[which]
    linear, move = m[:, :, :3], m[:, :, 3]
    v0 = np.einsum("nij,nj->ni", linear, p0) + move
    v1 = v0 + np.einsum("nij,nj->ni", linear, e1)
    v2 = v0 + np.einsum("nij,nj->ni", linear, e2)
    return which, v0, v1, v2
