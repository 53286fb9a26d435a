"""Ray against triangles (Möller–Trumbore) for arrays of (ray, triangle) pairs, in numpy.

Everything here works in float64 on pairs given row for row, so the same code serves
a mesh's own triangles, a heightmap's cells and one ray or ten thousand.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Barycentric slack: a ray through a shared edge or vertex hits at least one of the
# triangles meeting there, never slips between them.
EDGE_SLACK = 1e-9
PAIR_CHUNK = 1 << 20  # pairs tested at once: bounds the temporaries (~100 MB at most)


@dataclass
class PairHits:
    """Per pair: ``t`` along the ray (inf for a miss) and whether the front face was hit.

    The front face is the counter-clockwise one, the side ``cross(e1, e2)`` points to.
    """

    t: np.ndarray
    front: np.ndarray


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (n, 3) arrays: ``np.cross`` spends more on moving axes
    about than on the arithmetic for the short batches a single ray makes."""
    out = np.empty_like(a)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def ray_triangles(
    origins: np.ndarray,
    directions: np.ndarray,
    v0: np.ndarray,
    e1: np.ndarray,
    e2: np.ndarray,
    t_max: np.ndarray,
    back_faces: bool = True,
) -> PairHits:
    """Möller–Trumbore for pairs: ray ``k`` against triangle ``(v0, v0 + e1, v0 + e2)[k]``.

    ``t`` is in units of each ray's own direction (not normalised: an affine map of a
    ray and a triangle keeps ``t``, which is what lets a mesh be tested in its own space).
    """
    pvec = cross(directions, e2)
    det = np.einsum("ij,ij->i", e1, pvec)
    # A ray in a triangle's plane (det 0) gives inf or NaN below; the det test drops it.
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / det
        tvec = origins - v0
        u = np.einsum("ij,ij->i", tvec, pvec) * inv
        qvec = cross(tvec, e1)
        v = np.einsum("ij,ij->i", directions, qvec) * inv
        t = np.einsum("ij,ij->i", e2, qvec) * inv
        scale = np.einsum("ij,ij->i", e1, e1) * np.einsum("ij,ij->i", directions, directions)
        hit = np.abs(det) > 1e-14 * scale
        hit &= (u >= -EDGE_SLACK) & (v >= -EDGE_SLACK) & (u + v <= 1.0 + EDGE_SLACK)
        hit &= (t >= 0.0) & (t <= t_max)
    front = det > 0.0  # det = -dot(d, cross(e1, e2)): the ray runs against the normal
    if not back_faces:
        hit &= front
    return PairHits(np.where(hit, t, np.inf), front)


def nearest_per_ray(rays: np.ndarray, t: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """For each of ``count`` rays, the smallest ``t`` among its pairs and that pair's index.

    Rays with no finite ``t`` get ``inf`` and index -1. Ties go to the earlier pair.
    """
    best = np.full(count, np.inf)
    index = np.full(count, -1, dtype=np.int64)
    finite = np.flatnonzero(np.isfinite(t))
    if finite.size == 0:
        return best, index
    r, tt = rays[finite], t[finite]
    order = np.lexsort((tt, r))
    sorted_rays = r[order]
    first = np.ones(order.size, dtype=bool)
    first[1:] = sorted_rays[1:] != sorted_rays[:-1]
    winners = order[first]
    best[r[winners]] = tt[winners]
    index[r[winners]] = finite[winners]
    return best, index


def strip_to_triangles(indices: np.ndarray) -> np.ndarray:
    """A triangle strip's vertex indices as (n, 3) triangles, each wound as GL draws it."""
    k = np.arange(max(len(indices) - 2, 0))
    odd = (k % 2).astype(bool)
    first = np.where(odd, k + 1, k)
    second = np.where(odd, k, k + 1)
    tris = np.stack([indices[first], indices[second], indices[k + 2]], axis=1)
    keep = (tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 0] != tris[:, 2])
    return tris[keep]
