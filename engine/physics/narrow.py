"""Exact tests between pairs of shapes, for arrays of pairs at once (numpy, float64).

Spheres and capsules are both a segment with a radius (a sphere's segment is a point),
so every pair reduces to four questions: segment against segment (closed form), segment
against an oriented box (exact: in the box's own space the squared distance is a
piecewise quadratic of the segment's parameter), segment against a triangle (the
distance from a point moving along a segment to a convex set is convex in its parameter,
so a golden-section search finds the nearest pair to within ``GOLDEN_STEPS``' precision),
and box against box or triangle (separating axes). Each gives whether the pair
overlaps and, for the character controller and contact events, the normal from the first
shape to the second and how deep they overlap.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from engine.queries.triangles import cross

GOLDEN_STEPS = 32  # 0.618**32 ~ 2e-7 of a segment's length
_INV_PHI = (np.sqrt(5.0) - 1.0) / 2.0
_EPS = 1e-12
_UP = np.array([0.0, 1.0, 0.0])


@dataclass
class Contacts:
    """Per pair: whether the shapes overlap, the unit normal from the first to the second
    and the depth along it (how far the first must move back along it to part).

    ``surface`` is the second shape's own outward normal where they meet: a box's face
    (its most upward one at an edge), a triangle's face. At a ledge's edge the contact
    normal leans over while the surface is the ledge's top: what a character stands on.
    """

    overlap: np.ndarray
    normal: np.ndarray
    depth: np.ndarray
    surface: np.ndarray
    point: np.ndarray  # where they meet, on the second shape

    @classmethod
    def empty(cls, count: int) -> Contacts:
        up = np.tile(_UP, (count, 1))
        return cls(np.zeros(count, bool), up, np.zeros(count), up.copy(), np.zeros((count, 3)))

    def take(self, rows: np.ndarray) -> Contacts:
        return Contacts(*(getattr(self, name)[rows] for name in CONTACT_FIELDS))


CONTACT_FIELDS = ("overlap", "normal", "depth", "surface", "point")


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", a, b)


def _unit(v: np.ndarray, fallback: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors and lengths; a zero vector becomes ``fallback`` (default +Y)."""
    length = np.sqrt(dot(v, v))
    safe = length > _EPS
    out = np.where(safe[:, None], v / np.maximum(length, _EPS)[:, None], _UP)
    if fallback is not None:
        out = np.where(safe[:, None], out, fallback)
    return out, length


def closest_on_segments(
    p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The nearest points of segments ``p1 q1`` and ``p2 q2`` (Ericson, 5.1.9), pair by pair;
    a segment may be a point."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, f = dot(d1, d1), dot(d2, d2), dot(d2, r)
    c, b = dot(d1, r), dot(d1, d2)
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > _EPS * np.maximum(a * e, _EPS), (b * f - c * e) / denom, 0.0)
        s = np.clip(np.nan_to_num(s), 0.0, 1.0)
        t = np.where(e > _EPS, (b * s + f) / np.maximum(e, _EPS), 0.0)
        low, high = t < 0.0, t > 1.0
        s = np.where(low, np.clip(-c / np.maximum(a, _EPS), 0.0, 1.0), s)
        s = np.where(high, np.clip((b - c) / np.maximum(a, _EPS), 0.0, 1.0), s)
        s = np.where(a > _EPS, s, 0.0)
        t = np.clip(t, 0.0, 1.0)
    return p1 + d1 * s[:, None], p2 + d2 * t[:, None]


def closest_on_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip(dot(p - a, ab) / np.maximum(dot(ab, ab), _EPS), 0.0, 1.0)
    return a + ab * t[:, None]


def closest_on_box(
    p: np.ndarray, centre: np.ndarray, rotation: np.ndarray, half: np.ndarray
) -> np.ndarray:
    """The nearest point of each oriented box (columns of ``rotation`` its unit axes) to p."""
    local = np.einsum("nji,nj->ni", rotation, p - centre)
    clamped = np.clip(local, -half, half)
    return centre + np.einsum("nij,nj->ni", rotation, clamped)


def closest_on_triangles(
    p: np.ndarray, v0: np.ndarray, v1: np.ndarray, v2: np.ndarray
) -> np.ndarray:
    """The nearest point of each triangle to p: inside its face, else on an edge."""
    e1, e2 = v1 - v0, v2 - v0
    n = cross(e1, e2)
    nn = np.maximum(dot(n, n), _EPS)
    w = p - v0
    # Barycentric coordinates of p's projection onto the plane.
    v = dot(cross(w, e2), n) / nn
    u = dot(cross(e1, w), n) / nn
    inside = (v >= 0.0) & (u >= 0.0) & (u + v <= 1.0)
    best = v0 + e1 * v[:, None] + e2 * u[:, None]
    best_d = np.where(inside, 0.0, np.inf)
    for a, b in ((v0, v1), (v1, v2), (v2, v0)):
        q = closest_on_segment(p, a, b)
        d = dot(p - q, p - q)
        better = ~inside & (d < best_d)
        best = np.where(better[:, None], q, best)
        best_d = np.where(better, d, best_d)
    return best


class _Set:
    """A convex set per pair whose nearest point a search asks for (triangles)."""

    def __init__(self, kind: str, *arrays: np.ndarray) -> None:
        self.kind, self.arrays = kind, arrays

    def of(self, rows: np.ndarray) -> _Set:
        return _Set(self.kind, *(x[rows] for x in self.arrays))

    def __call__(self, points: np.ndarray) -> np.ndarray:
        v0, v1, v2 = self.arrays
        return closest_on_triangles(points, v0, v1, v2)


def _golden(a: np.ndarray, b: np.ndarray, nearest: _Set) -> tuple[np.ndarray, np.ndarray]:
    """The point of segment ``a b`` nearest a convex set, and the set's point nearest it:
    ``nearest(points)`` gives the set's nearest point to each. Segments that are points
    (spheres) are answered without a search."""
    d = b - a
    long = dot(d, d) > _EPS
    if not long.all():
        p, q = a.copy(), nearest(a)
        if long.any():
            rows = np.flatnonzero(long)
            p[rows], q[rows] = _golden(a[rows], b[rows], nearest.of(rows))
        return p, q
    low, high = np.zeros(len(a)), np.ones(len(a))

    def distance(t: np.ndarray) -> np.ndarray:
        x = a + d * t[:, None]
        gap = x - nearest(x)
        return dot(gap, gap)

    for _ in range(GOLDEN_STEPS):
        x1 = high - _INV_PHI * (high - low)
        x2 = low + _INV_PHI * (high - low)
        left = distance(x1) <= distance(x2)  # the minimum lies in [low, x2]
        high = np.where(left, x2, high)
        low = np.where(left, low, x1)
    p = a + d * ((low + high) / 2.0)[:, None]
    return p, nearest(p)


def segment_box_parameter(a: np.ndarray, d: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Where along each segment ``a + t d`` (t in 0..1) it comes nearest its box
    (-half..half, the box's own space), exactly.

    The squared distance to a box is a sum, over the axes the point lies outside, of
    squares of linear functions of t: between the (at most six) values of t where the
    point crosses a face plane it is one convex quadratic, whose minimum is closed-form.
    So the nearest point is among those crossings and each interval's clamped minimum:
    fifteen candidates a pair, tested at once.
    """
    n = len(a)
    with np.errstate(divide="ignore", invalid="ignore"):
        crossings = np.concatenate([(-half - a) / d, (half - a) / d], axis=1)
    crossings = np.where(np.isfinite(crossings), np.clip(crossings, 0.0, 1.0), 0.0)
    cuts = np.sort(np.concatenate([np.zeros((n, 1)), crossings, np.ones((n, 1))], axis=1), axis=1)
    middle = (cuts[:, :-1] + cuts[:, 1:]) / 2.0  # (n, 7): one t inside each interval
    x = a[:, None, :] + d[:, None, :] * middle[:, :, None]
    bound = half[:, None, :]
    outside = (x > bound) | (x < -bound)
    target = np.where(x > bound, bound, -bound)  # the face plane an outside axis is drawn to
    pull = np.where(outside, d[:, None, :] * (target - a[:, None, :]), 0.0).sum(axis=2)
    weight = np.where(outside, d[:, None, :] ** 2, 0.0).sum(axis=2)
    with np.errstate(divide="ignore", invalid="ignore"):
        best = np.where(weight > _EPS, pull / weight, middle)
    best = np.clip(best, cuts[:, :-1], cuts[:, 1:])
    candidates = np.concatenate([cuts, best], axis=1)  # (n, 15)
    x = a[:, None, :] + d[:, None, :] * candidates[:, :, None]
    gap = x - np.clip(x, -bound, bound)
    chosen = np.argmin((gap * gap).sum(axis=2), axis=1)
    return candidates[np.arange(n), chosen]


def round_against_round(
    a1: np.ndarray, b1: np.ndarray, r1: np.ndarray, a2: np.ndarray, b2: np.ndarray, r2: np.ndarray
) -> Contacts:
    """Spheres and capsules against spheres and capsules."""
    p, q = closest_on_segments(a1, b1, a2, b2)
    normal, distance = _unit(q - p)
    return Contacts(
        distance <= r1 + r2, normal, r1 + r2 - distance, -normal, q - normal * r2[:, None]
    )


def round_against_box(
    a: np.ndarray,
    b: np.ndarray,
    radius: np.ndarray,
    centre: np.ndarray,
    rotation: np.ndarray,
    half: np.ndarray,
) -> Contacts:
    """Spheres and capsules against oriented boxes; a core inside the box is pushed out
    through the nearest face."""

    # In the box's own space the nearest point is a clip: the search costs a few operations.
    to_world = rotation
    local_a = np.einsum("nji,nj->ni", rotation, a - centre)
    local_b = np.einsum("nji,nj->ni", rotation, b - centre)
    d = local_b - local_a
    t = np.zeros(len(a))
    long = np.flatnonzero(dot(d, d) > _EPS)  # capsules: a sphere's point needs no search
    if long.size:
        t[long] = segment_box_parameter(local_a[long], d[long], half[long])
    p = local_a + d * t[:, None]
    q = np.clip(p, -half, half)
    p = centre + np.einsum("nij,nj->ni", to_world, p)
    q = centre + np.einsum("nij,nj->ni", to_world, q)
    normal, distance = _unit(q - p)
    surface = _box_face(q, centre, rotation, half, -normal)
    inside = distance <= 1e-9
    if inside.any():
        local = np.einsum("nji,nj->ni", rotation[inside], p[inside] - centre[inside])
        room = half[inside] - np.abs(local)
        axis = np.argmin(room, axis=1)
        rows = np.arange(axis.size)
        sign = np.where(local[rows, axis] >= 0.0, 1.0, -1.0)
        out = rotation[inside][rows, :, axis] * sign[:, None]  # out of the box, nearest face
        normal[inside] = -out  # from the round shape into the box
        distance = distance.copy()
        distance[inside] = -room[rows, axis]
        surface[inside] = out
    return Contacts(distance <= radius, normal, radius - distance, surface, q)


def _box_face(
    q: np.ndarray, centre: np.ndarray, rotation: np.ndarray, half: np.ndarray, fallback: np.ndarray
) -> np.ndarray:
    """The outward face normal of each box at its surface point q: of the faces q lies
    on (one, or two or three at an edge or corner), the most upward."""
    local = np.einsum("nji,nj->ni", rotation, q - centre)
    on = np.abs(local) >= half - 1e-7 * np.maximum(half, 1.0)
    faces = np.swapaxes(rotation, 1, 2) * np.where(local >= 0.0, 1.0, -1.0)[:, :, None]
    height = np.where(on, faces[:, :, 1], -np.inf)
    best = np.argmax(height, axis=1)
    chosen = faces[np.arange(len(q)), best]
    return np.where(on.any(axis=1)[:, None], chosen, fallback)


def round_against_triangles(
    a: np.ndarray, b: np.ndarray, radius: np.ndarray, v0: np.ndarray, v1: np.ndarray, v2: np.ndarray
) -> Contacts:
    """Spheres and capsules against triangles; one through a triangle is pushed out to the
    side its middle is on."""

    p, q = _golden(a, b, _Set("triangles", v0, v1, v2))
    face, _ = _unit(cross(v1 - v0, v2 - v0))
    side = np.where(dot((a + b) / 2.0 - v0, face) >= 0.0, 1.0, -1.0)
    outward = face * side[:, None]
    normal, distance = _unit(q - p, fallback=-outward)
    return Contacts(distance <= radius, normal, radius - distance, outward, q)


def _separating(
    axes: np.ndarray,
    low1: np.ndarray,
    high1: np.ndarray,
    low2: np.ndarray,
    high2: np.ndarray,
    middle: np.ndarray,
) -> Contacts:
    """Overlap along every candidate axis (n, k): the pair overlaps if it does on all; the
    normal is the axis of least overlap, from the first shape towards the second; the
    contact point is only ``middle`` (between the two), not where they meet."""
    overlap = np.minimum(high1, high2) - np.maximum(low1, low2)
    usable = np.isfinite(overlap)
    overlap = np.where(usable, overlap, np.inf)
    touching = np.asarray((overlap >= 0.0).all(axis=1))
    axis = np.argmin(overlap, axis=1)
    rows = np.arange(len(axis))
    normal = axes[rows, axis]
    centre1 = (low1 + high1)[rows, axis] / 2.0
    centre2 = (low2 + high2)[rows, axis] / 2.0
    normal = normal * np.where(centre2 >= centre1, 1.0, -1.0)[:, None]
    return Contacts(touching, normal, overlap[rows, axis], -normal, middle)


def _box_axes(rotation: np.ndarray, other: np.ndarray) -> np.ndarray:
    """The box's three axes, ``other``'s (n, m, 3) directions and every cross product, unit
    length; a degenerate cross product (parallel edges) becomes NaN and is skipped."""
    own = np.swapaxes(rotation, 1, 2)  # (n, 3, 3): rows are the axes
    crosses = np.cross(own[:, :, None, :], other[:, None, :, :]).reshape(len(own), -1, 3)
    length = np.linalg.norm(crosses, axis=2, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        crosses = np.where(length > 1e-9, crosses / length, np.nan)
    return np.concatenate([own, other, crosses], axis=1)


def _box_extent(
    axes: np.ndarray, centre: np.ndarray, rotation: np.ndarray, half: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    middle = np.einsum("nkj,nj->nk", axes, centre)
    radius = np.abs(np.einsum("nkj,nji->nki", axes, rotation)) @ half[:, :, None]
    return middle - radius[:, :, 0], middle + radius[:, :, 0]


def box_against_box(
    c1: np.ndarray, r1: np.ndarray, h1: np.ndarray, c2: np.ndarray, r2: np.ndarray, h2: np.ndarray
) -> Contacts:
    """Oriented boxes by their 15 separating axes."""
    axes = _box_axes(r1, np.swapaxes(r2, 1, 2))
    low1, high1 = _box_extent(axes, c1, r1, h1)
    low2, high2 = _box_extent(axes, c2, r2, h2)
    return _separating(axes, low1, high1, low2, high2, (c1 + c2) / 2.0)


def box_against_triangles(
    centre: np.ndarray,
    rotation: np.ndarray,
    half: np.ndarray,
    v0: np.ndarray,
    v1: np.ndarray,
    v2: np.ndarray,
) -> Contacts:
    """Oriented boxes against triangles by their 13 separating axes."""
    edges = np.stack([v1 - v0, v2 - v1, v0 - v2], axis=1)
    face, _ = _unit(cross(v1 - v0, v2 - v0))
    axes = _box_axes(rotation, edges)[:, [0, 1, 2, *range(6, 15)]]
    axes = np.concatenate([axes, face[:, None, :]], axis=1)
    low1, high1 = _box_extent(axes, centre, rotation, half)
    corners = np.stack([v0, v1, v2], axis=1)  # (n, 3, 3)
    along = np.einsum("nkj,ncj->nkc", axes, corners)
    middle = (centre + (v0 + v1 + v2) / 3.0) / 2.0
    return _separating(axes, low1, high1, along.min(axis=2), along.max(axis=2), middle)
