"""The narrow phase for pairs of collider rows: each kind of pair to its exact test.

Pairs come as rows of two :class:`~engine.physics.shapes.Shapes`, ordered by kind
(round, box, mesh) so that each kind of pair is one group, tested in one call of
:mod:`engine.physics.narrow`. A mesh pair is tested against the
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
    ia: np.ndarray,
    second: Shapes,
    ib: np.ndarray,
    geometries: Sequence[Geometry | None],
    first_lows: np.ndarray,
    first_highs: np.ndarray,
) -> Contacts:
    """Contacts of pairs (``first`` row ``ia[k]``, ``second`` row ``ib[k]``); the first's
    kind is never above the second's (round, box, mesh: the caller orders each pair), and
    ``first_lows``/``first_highs`` are the first rows' world boxes (to find a mesh's
    triangles near them). Each group gathers only the fields its test reads."""
    out = Contacts.empty(len(ia))
    kind_a, kind_b = first.kind[ia], second.kind[ib]
    for group in ((ROUND, ROUND), (ROUND, BOX), (BOX, BOX), (ROUND, MESH), (BOX, MESH)):
        rows = np.flatnonzero((kind_a == group[0]) & (kind_b == group[1]))
        if rows.size == 0:
            continue
        i, j = ia[rows], ib[rows]
        if group[1] == MESH:
            found = _against_mesh(
                first.take(i), second.take(j), geometries, first_lows[i], first_highs[i]
            )
        else:
            found = _test(group, first, i, second, j)
        for name in CONTACT_FIELDS:
            getattr(out, name)[rows] = getattr(found, name)
    out.overlap &= (kind_a != NONE) & (kind_b != NONE)
    return out


def _test(group: tuple[int, int], a: Shapes, i: np.ndarray, b: Shapes, j: np.ndarray) -> Contacts:
    if group == (ROUND, ROUND):
        return narrow.round_against_round(
            a.seg_a[i], a.seg_b[i], a.radius[i], b.seg_a[j], b.seg_b[j], b.radius[j]
        )
    if group == (ROUND, BOX):
        return narrow.round_against_box(
            a.seg_a[i], a.seg_b[i], a.radius[i], b.centre[j], b.rotation[j], b.half[j]
        )
    return narrow.box_against_box(
        a.centre[i], a.rotation[i], a.half[i], b.centre[j], b.rotation[j], b.half[j]
    )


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
