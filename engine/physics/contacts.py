"""The narrow phase for pairs of collider rows: each kind of pair to its exact test.

Pairs come as two :class:`~engine.physics.shapes.Shapes`, the first and the second
member of every pair, row for row; they are sorted by the kinds they join (round, box,
mesh), each group is tested in one call of :mod:`engine.physics.narrow`, and the normals
of pairs tested the other way round are turned back. A mesh pair is tested against the
mesh's triangles near the other shape, and answers with its deepest triangle. Two mesh
colliders never meet (neither is meant to move).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from engine.physics import narrow
from engine.physics.meshes import near_triangles
from engine.physics.narrow import CONTACT_FIELDS, Contacts
from engine.physics.shapes import BOX, MESH, NONE, ROUND, Shapes
from engine.queries.geometry import Geometry


def pair_contacts(
    first: Shapes,
    second: Shapes,
    geometries: Sequence[Geometry | None],
    lows: np.ndarray,
    highs: np.ndarray,
) -> Contacts:
    """Contacts of pairs (first[k], second[k]); ``lows``/``highs`` are each pair's first
    and second world boxes stacked ((2, n, 3)), to find a mesh's nearby triangles."""
    count = len(first.kind)
    out = Contacts.empty(count)
    swap = first.kind > second.kind
    a = _merge(first, second, swap)
    b = _merge(second, first, swap)
    low_a = np.where(swap[:, None], lows[1], lows[0])
    high_a = np.where(swap[:, None], highs[1], highs[0])
    for kind_a, kind_b in ((ROUND, ROUND), (ROUND, BOX), (BOX, BOX), (ROUND, MESH), (BOX, MESH)):
        rows = np.flatnonzero((a.kind == kind_a) & (b.kind == kind_b))
        if rows.size == 0:
            continue
        sa, sb = a.take(rows), b.take(rows)
        if kind_b == MESH:
            found = _against_mesh(sa, sb, geometries, low_a[rows], high_a[rows])
        else:
            found = _test(kind_a, kind_b, sa, sb)
        for name in CONTACT_FIELDS:
            getattr(out, name)[rows] = getattr(found, name)
    out.normal[swap] *= -1.0
    out.surface[swap] = out.normal[swap]  # the first shape's own face is not kept
    out.overlap &= (first.kind != NONE) & (second.kind != NONE)
    return out


def _merge(x: Shapes, y: Shapes, use_y: np.ndarray) -> Shapes:
    """Row k from ``y`` where ``use_y[k]``, else from ``x``."""
    fields = {}
    for name in ("kind", "centre", "rotation", "half", "seg_a", "seg_b", "radius", "matrix"):
        xs, ys = getattr(x, name), getattr(y, name)
        pick = use_y.reshape((-1,) + (1,) * (xs.ndim - 1))
        fields[name] = np.where(pick, ys, xs)
    fields["geometry"] = np.where(use_y, y.geometry, x.geometry)
    return Shapes(**fields)


def _test(kind_a: int, kind_b: int, a: Shapes, b: Shapes) -> Contacts:
    if kind_a == ROUND and kind_b == ROUND:
        return narrow.round_against_round(a.seg_a, a.seg_b, a.radius, b.seg_a, b.seg_b, b.radius)
    if kind_a == ROUND:
        return narrow.round_against_box(a.seg_a, a.seg_b, a.radius, b.centre, b.rotation, b.half)
    return narrow.box_against_box(a.centre, a.rotation, a.half, b.centre, b.rotation, b.half)


def _against_mesh(
    a: Shapes,
    mesh: Shapes,
    geometries: Sequence[Geometry | None],
    lows: np.ndarray,
    highs: np.ndarray,
) -> Contacts:
    """Each shape against the triangles of its pair's mesh near its box; the deepest wins."""
    count = len(a.kind)
    out = Contacts.empty(count)
    for g in np.unique(mesh.geometry).tolist():
        geometry = geometries[g] if g >= 0 else None
        if geometry is None:
            continue
        rows = np.flatnonzero(mesh.geometry == g)
        which, v0, v1, v2 = near_triangles(geometry, mesh.matrix[rows], lows[rows], highs[rows])
        if which.size == 0:
            continue
        pair = rows[which]
        if a.kind[rows[0]] == ROUND:
            found = narrow.round_against_triangles(
                a.seg_a[pair], a.seg_b[pair], a.radius[pair], v0, v1, v2
            )
        else:
            found = narrow.box_against_triangles(
                a.centre[pair], a.rotation[pair], a.half[pair], v0, v1, v2
            )
        _deepest(out, pair, found)
    return out


def _deepest(out: Contacts, pair: np.ndarray, found: Contacts) -> None:
    """Per pair, the overlapping triangle it overlaps most (if any) answers for it."""
    hit = np.flatnonzero(found.overlap)
    if hit.size == 0:
        return
    order = np.lexsort((-found.depth[hit], pair[hit]))
    chosen = hit[order]
    first = np.r_[True, pair[chosen][1:] != pair[chosen][:-1]]
    chosen = chosen[first]
    rows = pair[chosen]
    better = ~out.overlap[rows] | (found.depth[chosen] > out.depth[rows])
    rows, chosen = rows[better], chosen[better]
    for name in CONTACT_FIELDS:
        getattr(out, name)[rows] = getattr(found, name)[chosen]
