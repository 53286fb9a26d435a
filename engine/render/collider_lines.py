"""Collider outlines as line segments, in bulk: what the colliders debug view draws.

Boxes are their twelve edges, spheres three great circles, capsules a circle round each
end and four lines joining them, mesh colliders their world box. All in numpy over the
physics scene's world shapes (:mod:`engine.physics.shapes`), so a thousand colliders
cost one pass, not a thousand.
"""

from __future__ import annotations

import numpy as np

from engine.physics.shapes import BOX, MESH, ROUND, ColliderSet

SEGMENTS = 24  # of each circle
SOLID = (0.2, 1.0, 0.3)
TRIGGER = (1.0, 0.85, 0.2)
TOUCHING = (1.0, 0.25, 0.2)

_SIGNS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], np.float64)
# Pairs of corners (indices into _SIGNS) that differ in one sign: a box's edges.
_EDGES = np.array(
    [(i, j) for i in range(8) for j in range(i + 1, 8) if np.sum(_SIGNS[i] != _SIGNS[j]) == 1]
)
_ANGLES = np.linspace(0.0, 2.0 * np.pi, SEGMENTS + 1)
_CIRCLE = np.stack([np.cos(_ANGLES), np.sin(_ANGLES)], axis=1)  # (SEGMENTS + 1, 2)


def box_lines(centre: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """(n * 24, 3) segment ends of boxes; ``axes`` (n, 3, 3) are half edges as columns."""
    corners = centre[:, None, :] + np.einsum("nij,kj->nki", axes, _SIGNS)  # (n, 8, 3)
    return corners[:, _EDGES.reshape(-1), :].reshape(-1, 3)


def circle_lines(centre: np.ndarray, u: np.ndarray, v: np.ndarray, radius: np.ndarray):
    """(n * 2 * SEGMENTS, 3) segment ends of circles spanned by unit ``u`` and ``v``."""
    points = centre[:, None, :] + radius[:, None, None] * (
        _CIRCLE[None, :, 0:1] * u[:, None, :] + _CIRCLE[None, :, 1:2] * v[:, None, :]
    )  # (n, SEGMENTS + 1, 3)
    ends = np.stack([points[:, :-1], points[:, 1:]], axis=2)  # (n, SEGMENTS, 2, 3)
    return ends.reshape(-1, 3)


def outline(found: ColliderSet, touching: set[int]) -> tuple[np.ndarray, np.ndarray]:
    """Segment ends (m, 3) and their colours (m, 3) for every live collider; those whose
    entity is in ``touching`` in the contact colour, triggers in theirs."""
    live = np.flatnonzero(found.live)
    shapes = found.world
    pieces: list[np.ndarray] = []
    owners: list[np.ndarray] = []
    rows = live[shapes.kind[live] == BOX]
    if rows.size:
        axes = shapes.rotation[rows] * shapes.half[rows][:, None, :]
        pieces.append(box_lines(shapes.centre[rows], axes))
        owners.append(np.repeat(rows, 24))
    rows = live[shapes.kind[live] == MESH]
    if rows.size:
        middle = (found.lows[rows] + found.highs[rows]) / 2.0
        half = (found.highs[rows] - found.lows[rows]) / 2.0
        axes = np.einsum("ij,nj->nij", np.identity(3), half)
        pieces.append(box_lines(middle, axes))
        owners.append(np.repeat(rows, 24))
    rows = live[shapes.kind[live] == ROUND]
    if rows.size:
        lines, whose = _round_lines(shapes.seg_a[rows], shapes.seg_b[rows], shapes.radius[rows])
        pieces.append(lines)
        owners.append(rows[whose])
    if not pieces:
        return np.zeros((0, 3), np.float32), np.zeros((0, 3), np.float32)
    ends, row_of = np.concatenate(pieces), np.concatenate(owners)
    colours = np.where(found.trigger[row_of][:, None], TRIGGER, SOLID)
    if touching:
        hit = np.isin(found.entity[row_of], np.fromiter(touching, np.int64))
        colours = np.where(hit[:, None], TOUCHING, colours)
    return ends.astype(np.float32), colours.astype(np.float32)


def _round_lines(a: np.ndarray, b: np.ndarray, radius: np.ndarray):
    """Spheres (a == b): three great circles; capsules: a ring at each end of the core
    segment, three circles at the ends for the caps' outline, and four joining lines."""
    n = a.shape[0]
    axis = b - a
    length = np.linalg.norm(axis, axis=1)
    up = np.where(length[:, None] > 1e-9, axis / np.maximum(length, 1e-12)[:, None], [0, 1, 0])
    side = np.cross(up, np.where(np.abs(up[:, 0:1]) < 0.9, [1.0, 0, 0], [0, 0, 1.0]))
    side /= np.linalg.norm(side, axis=1, keepdims=True)
    front = np.cross(up, side)
    parts, whose = [], []
    for centre in (a, b):
        for u, v in ((side, front), (side, up), (front, up)):
            parts.append(circle_lines(centre, u, v, radius))
            whose.append(np.repeat(np.arange(n), 2 * SEGMENTS))
    for offset in (side, -side, front, -front):
        ends = np.stack([a + offset * radius[:, None], b + offset * radius[:, None]], axis=1)
        parts.append(ends.reshape(-1, 3))
        whose.append(np.repeat(np.arange(n), 2))
    return np.concatenate(parts), np.concatenate(whose)
