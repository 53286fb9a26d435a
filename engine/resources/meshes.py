"""Geometry builders: vertex arrays on the CPU, ready for the resource manager to upload.

Every mesh carries positions, normals, tangents (w = handedness, so the bitangent is
``cross(N, T) * w``), texture coordinates and colours, so any lit program can draw it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TypeAlias

import numpy as np

# Interleaved layout shared by every mesh and every program: 16 floats, 64 bytes.
VERTEX_ATTRIBUTES: tuple[tuple[str, int], ...] = (
    ("in_position", 3),
    ("in_normal", 3),
    ("in_tangent", 4),
    ("in_texcoord", 2),
    ("in_colour", 4),
)
VERTEX_FLOATS = sum(size for _, size in VERTEX_ATTRIBUTES)

Vec3Tuple: TypeAlias = tuple[float, float, float]


@dataclass
class MeshData:
    positions: np.ndarray  # (n, 3) float32
    normals: np.ndarray  # (n, 3)
    tangents: np.ndarray  # (n, 4)
    texcoords: np.ndarray  # (n, 2)
    colours: np.ndarray  # (n, 4)
    indices: np.ndarray | None  # (m,) uint32, or None for a plain vertex list
    primitive: str = "triangles"  # "triangles", "triangle_strip", "lines" or "points"
    texcoords1: np.ndarray | None = None  # (n, 2): a second UV set, for model files
    joints: np.ndarray | None = None  # (n, 4) float32 joint numbers of a skinned mesh
    weights: np.ndarray | None = None  # (n, 4) float32 their weights, summing to 1
    # The interleaved block the attributes view, for a mesh built in_block.
    _block: np.ndarray | None = field(default=None, init=False, repr=False, compare=False)

    @classmethod
    def white(
        cls,
        positions: np.ndarray,
        normals: np.ndarray,
        tangents: np.ndarray,
        texcoords: np.ndarray,
        indices: np.ndarray | None,
        primitive: str = "triangles",
    ) -> MeshData:
        """A mesh with white vertex colours, every array cast to the upload types."""
        f32 = np.float32
        return cls(
            np.asarray(positions, f32),
            np.asarray(normals, f32),
            np.asarray(tangents, f32),
            np.asarray(texcoords, f32),
            np.ones((len(positions), 4), dtype=f32),
            None if indices is None else np.asarray(indices, np.uint32),
            primitive,
        )

    @classmethod
    def in_block(
        cls, vertices: int, indices: np.ndarray | None, primitive: str = "triangles"
    ) -> MeshData:
        """A mesh whose attributes are column views of one interleaved float32 block.

        Builders fill the views in place; :meth:`interleaved` then hands back the block
        itself, so a big mesh (a 4097 x 4097 heightmap is 1 GiB of vertices) is never
        copied to be interleaved. Colours start white.
        """
        block = np.empty((vertices, VERTEX_FLOATS), dtype=np.float32)
        views = []
        offset = 0
        for _, size in VERTEX_ATTRIBUTES:
            views.append(block[:, offset : offset + size])
            offset += size
        positions, normals, tangents, texcoords, colours = views
        colours[:] = 1.0
        mesh = cls(positions, normals, tangents, texcoords, colours, indices, primitive)
        mesh._block = block
        return mesh

    @property
    def vertex_count(self) -> int:
        return int(self.positions.shape[0])

    def bounds(
        self,
    ) -> tuple[Vec3Tuple, float, Vec3Tuple, Vec3Tuple]:
        """A bounding sphere (centre of the box, radius to the farthest vertex) and box."""
        if self.positions.size == 0:
            zero = (0.0, 0.0, 0.0)
            return zero, 0.0, zero, zero
        low = self.positions.min(axis=0).astype(np.float64)
        high = self.positions.max(axis=0).astype(np.float64)
        centre = (low + high) / 2.0
        radius = float(np.sqrt(((self.positions - centre) ** 2).sum(axis=1).max()))
        return _floats3(centre), radius, _floats3(low), _floats3(high)

    def interleaved(self) -> np.ndarray:
        """Return one float32 array in :data:`VERTEX_ATTRIBUTES` order.

        A mesh built :meth:`in_block` (and not reassigned since) is that block already;
        otherwise written column block by column block into one array: no stacked copy to
        cast again, which for a 1025 x 1025 terrain (67 MB) is most of the build time.
        """
        block = self._block
        parts = (self.positions, self.normals, self.tangents, self.texcoords, self.colours)
        if block is not None and all(part.base is block for part in parts):
            return block
        out = np.empty((self.vertex_count, VERTEX_FLOATS), dtype=np.float32)
        start = 0
        for part in parts:
            width = part.shape[1]
            out[:, start : start + width] = part
            start += width
        return out


def _floats3(values: np.ndarray) -> Vec3Tuple:
    x, y, z = (float(v) for v in values)
    return x, y, z


def quad() -> MeshData:
    """A 2x2 quad in the XY plane facing -Z, drawn as a triangle strip (as in the tutorial)."""
    positions = np.array([[-1, -1, 0], [-1, 1, 0], [1, -1, 0], [1, 1, 0]], dtype=np.float32)
    texcoords = np.array([[0, 1], [0, 0], [1, 1], [1, 0]], dtype=np.float32)
    normals = np.tile(np.array([0, 0, -1], dtype=np.float32), (4, 1))
    # v grows as y falls, so dP/dv = -Y = cross(N, T): handedness +1.
    tangents = np.tile(np.array([1, 0, 0, 1], dtype=np.float32), (4, 1))
    return MeshData.white(positions, normals, tangents, texcoords, None, "triangle_strip")


def heightmap(
    heights: np.ndarray,
    cell_size: float = 16.0,
    height_scale: float = 1.25,
    uv_scale: float = 1.0 / 16.0,
    with_indices: bool = True,
) -> MeshData:
    """Grid mesh over ``heights`` (rows = z, columns = x), normals from central differences.

    Sample (row i, column j) sits at ``(j * cell_size, h * height_scale, i * cell_size)``
    with texture coordinates ``(j, i) * uv_scale``; vectorised, no per-vertex Python.
    ``with_indices=False`` leaves the triangles out, for a terrain whose chunks index the
    vertices themselves (:mod:`engine.resources.terrain_chunks`).
    """
    h = np.asarray(heights, dtype=np.float32)
    rows, cols = h.shape
    # Written straight into the interleaved block, one attribute at a time: the mesh costs
    # its own size plus a few rows x cols float32 temporaries, not several copies of itself.
    indices = grid_indices(rows, cols) if with_indices else None
    mesh = MeshData.in_block(rows * cols, indices)
    world_h = h * np.float32(height_scale)
    jj = np.arange(cols, dtype=np.float32)[None, :]
    ii = np.arange(rows, dtype=np.float32)[:, None]
    grid = (rows, cols)
    positions = mesh.positions.reshape(rows, cols, 3)
    positions[..., 0] = jj * np.float32(cell_size)
    positions[..., 1] = world_h
    positions[..., 2] = ii * np.float32(cell_size)
    texcoords = mesh.texcoords.reshape(rows, cols, 2)
    texcoords[..., 0] = jj * np.float32(uv_scale)
    texcoords[..., 1] = ii * np.float32(uv_scale)

    # Slopes in world units: central differences inside, one-sided at the border.
    dh_dz, dh_dx = np.gradient(world_h, np.float32(cell_size))
    del world_h
    inv_len = 1.0 / np.sqrt(dh_dx * dh_dx + dh_dz * dh_dz + np.float32(1.0))
    normals = mesh.normals.reshape(*grid, 3)
    normals[..., 0] = -dh_dx * inv_len
    normals[..., 1] = inv_len
    normals[..., 2] = -dh_dz * inv_len
    del dh_dz, inv_len

    # Tangent = dP/du = (1, dh/dx, 0): already orthogonal to (-dh/dx, 1, -dh/dz).
    # v grows with +Z and cross(N, T) = cross(+Y, +X) = -Z, so the handedness is -1.
    inv_t = 1.0 / np.sqrt(np.float32(1.0) + dh_dx * dh_dx)
    tangents = mesh.tangents.reshape(*grid, 4)
    tangents[..., 0] = inv_t
    tangents[..., 1] = dh_dx * inv_t
    tangents[..., 2] = 0.0
    tangents[..., 3] = -1.0
    return mesh


def grid_indices(rows: int, cols: int) -> np.ndarray:
    """Two counter-clockwise (seen from +Y) triangles per grid cell, as uint32."""
    # (a, b, c): a=(i, j), b=(i+1, j), c=(i+1, j+1) winds counter-clockwise seen from +Y.
    a, b, c, d = grid_corners(rows, cols)
    return np.stack([a, b, c, c, d, a], axis=1).reshape(-1).astype(np.uint32)


def sphere(segments: int = 48, rings: int = 24) -> MeshData:
    """A unit UV sphere with outward normals and tangents along increasing longitude."""
    lon = np.linspace(0.0, 2.0 * np.pi, segments + 1, dtype=np.float64)
    lat = np.linspace(0.0, np.pi, rings + 1, dtype=np.float64)
    lon_g, lat_g = np.meshgrid(lon, lat)  # rows = latitude from the north pole
    x = np.sin(lat_g) * np.sin(lon_g)
    y = np.cos(lat_g)
    z = np.sin(lat_g) * np.cos(lon_g)
    normals = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    tangents = np.stack([np.cos(lon_g), np.zeros_like(lon_g), -np.sin(lon_g)], axis=-1).reshape(
        -1, 3
    )
    uv = np.stack([lon_g / (2 * np.pi), 1.0 - lat_g / np.pi], axis=-1).reshape(-1, 2)
    # v grows northwards and cross(N, T) points north too (at the equator facing +Z,
    # cross(+Z, +X) = +Y), so the handedness is +1.
    tangents4 = np.hstack([tangents, np.ones((tangents.shape[0], 1))])
    # Winding: counter-clockwise seen from outside.
    return MeshData.white(normals, normals, tangents4, uv, grid_indices(rings + 1, segments + 1))


def grid_corners(rows: int, cols: int) -> tuple[np.ndarray, ...]:
    """Each cell's corners (i, j), (i+1, j), (i+1, j+1), (i, j+1) as vertex indices."""
    base = (
        np.arange(rows - 1, dtype=np.uint32)[:, None] * np.uint32(cols)
        + np.arange(cols - 1, dtype=np.uint32)[None, :]
    ).reshape(-1)
    return base, base + cols, base + cols + 1, base + 1


def cube() -> MeshData:
    """A unit cube (-1..1) with 24 vertices so each face has its own normal and tangent."""
    # (normal, tangent, bitangent) per face; corners = n + s*t + u*b for s,u in -1..1
    faces = [
        ((1, 0, 0), (0, 0, -1), (0, 1, 0)),
        ((-1, 0, 0), (0, 0, 1), (0, 1, 0)),
        ((0, 1, 0), (1, 0, 0), (0, 0, -1)),
        ((0, -1, 0), (1, 0, 0), (0, 0, 1)),
        ((0, 0, 1), (1, 0, 0), (0, 1, 0)),
        ((0, 0, -1), (-1, 0, 0), (0, 1, 0)),
    ]
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=np.float32)
    positions, normals, tangents, uvs, indices = [], [], [], [], []
    for f, (n, t, b) in enumerate(faces):
        n_, t_, b_ = (np.array(v, dtype=np.float32) for v in (n, t, b))
        positions.append(n_ + corners[:, :1] * t_ + corners[:, 1:] * b_)
        normals.append(np.tile(n_, (4, 1)))
        handedness = float(np.sign(np.dot(np.cross(n_, t_), b_)))
        tangents.append(np.tile(np.append(t_, handedness), (4, 1)))
        uvs.append((corners + 1.0) / 2.0)
        o = 4 * f
        indices += [o, o + 1, o + 2, o + 2, o + 3, o]
    return MeshData.white(
        np.vstack(positions),
        np.vstack(normals),
        np.vstack(tangents),
        np.vstack(uvs),
        np.array(indices, np.uint32),
    )


def circles(segments: int = 64) -> MeshData:
    """Three unit circles round the origin, in the XY, XZ and YZ planes, as line pairs.

    Scaled to a light's radius they show how far its light reaches (the light-radii
    debug view); the normals point away from the centre.
    """
    angles = np.linspace(0.0, 2.0 * np.pi, segments + 1)
    ring = np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    # Each segment as a (start, end) pair, so the list draws as GL_LINES.
    segment_ends = np.stack([ring[:-1], ring[1:]], axis=1).reshape(-1, 2)
    lines = []
    for a, b in ((0, 1), (0, 2), (1, 2)):  # the two axes each circle spans
        points = np.zeros((len(segment_ends), 3))
        points[:, a], points[:, b] = segment_ends[:, 0], segment_ends[:, 1]
        lines.append(points)
    positions = np.vstack(lines)
    count = len(positions)
    tangents = np.tile(np.array([1.0, 0.0, 0.0, 1.0]), (count, 1))
    texcoords = np.zeros((count, 2))
    return MeshData.white(positions, positions, tangents, texcoords, None, "lines")
