"""Static batching: still instances merged, pre-transformed, into shared vertex buffers.

Opt in per pass (``InstancedMeshPass.settle_frames``; the lit pass can). Measured on
llvmpipe it is no clear win: instancing already draws a batch in one call and reads
64 bytes an instance, while merged vertices read 64 bytes a vertex.

What Panda3D's ``flattenStrong`` does by hand, done by the instanced passes on their own:
a member whose transform has not changed for ``settle_frames`` frames joins a *group*,
one per batch and world cell, whose vertices are already in world space with the
instance colour folded in. A group is one plain draw of a ``STATIC`` program variant
(``include/instance.vert.glsl``), whose vertex stage has no model maths left: on a CPU
renderer, where a scene of many small meshes is vertex-bound, that is most of the saving.
A member that moves (or leaves the pass) is taken out of its group, and only that group
is rebuilt; groups are culled as wholes by their bounding spheres.

Left out: translucent batches (sorted per instance), mirrored members (their triangles
wind the other way), meshes without an index buffer, skinned or two-UV meshes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import moderngl
import numpy as np

from engine.resources import meshes
from engine.resources.manager import GpuMesh

CELL = 150.0  # world units a side of the cells groups are cut into (culled as wholes)
SETTLE_FRAMES = 30  # a reasonable ``settle_frames`` for a pass that opts in


@dataclass
class Group:
    """One batch's merged members inside one cell: a vertex and an index buffer."""

    batch_id: int
    cell: tuple[int, int, int]
    entities: set[int] = field(default_factory=set)
    gpu: GpuMesh | None = None
    centre: np.ndarray = field(default_factory=lambda: np.zeros(3))
    radius: float = 0.0
    dirty: bool = True

    def release(self) -> None:
        if self.gpu is not None:
            for vao in self.gpu.vertex_arrays.values():
                vao.release()
            self.gpu.vbo.release()
            if self.gpu.ibo is not None:
                self.gpu.ibo.release()
            self.gpu = None

    @property
    def nbytes(self) -> int:
        if self.gpu is None:
            return 0
        return self.gpu.vbo.size + (self.gpu.ibo.size if self.gpu.ibo is not None else 0)


def cell_of(centres: np.ndarray, size: float = CELL) -> np.ndarray:
    """The integer cell of each world position, (n, 3)."""
    return np.floor(np.asarray(centres, dtype=np.float64) / size).astype(np.int64)


def merged_vertices(
    data: meshes.MeshData, matrices: np.ndarray, colours: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``data`` placed by each of ``matrices`` (n, 4, 4), tinted by ``colours`` (n, 4).

    Normals go through the cofactor matrix as in ``include/instance.vert.glsl`` (members
    are never mirrored, so its sign is +1) and are normalised, as the vertex stage would.
    Returns the interleaved vertices (n * v, 16) and the indices (n * m,), uint32.
    """
    m = np.asarray(matrices[:, :3, :3], dtype=np.float64)
    columns = m.transpose(0, 2, 1)  # columns[:, j] = the matrix's column j
    cof = np.stack(
        [
            np.cross(columns[:, 1], columns[:, 2]),
            np.cross(columns[:, 2], columns[:, 0]),
            np.cross(columns[:, 0], columns[:, 1]),
        ],
        axis=2,
    )  # its columns are the crosses, as GLSL's mat3(c0, c1, c2)
    positions = np.einsum("nij,vj->nvi", m, data.positions) + matrices[:, None, :3, 3]
    normals = _normalised(np.einsum("nij,vj->nvi", cof, data.normals))
    tangents = _normalised(np.einsum("nij,vj->nvi", m, data.tangents[:, :3]))
    count, per = len(matrices), data.vertex_count
    out = np.empty((count, per, meshes.VERTEX_FLOATS), dtype=np.float32)
    out[:, :, 0:3] = positions
    out[:, :, 3:6] = normals
    out[:, :, 6:9] = tangents
    out[:, :, 9] = data.tangents[None, :, 3]
    out[:, :, 10:12] = data.texcoords[None]
    out[:, :, 12:16] = data.colours[None] * colours[:, None, :]
    assert data.indices is not None
    offsets = (np.arange(count, dtype=np.int64) * per)[:, None]
    indices = (data.indices[None, :].astype(np.int64) + offsets).astype(np.uint32).ravel()
    return out.reshape(count * per, meshes.VERTEX_FLOATS), indices


def _normalised(vectors: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(vectors, axis=-1, keepdims=True)
    return vectors / np.maximum(length, 1e-20)


def upload_group(
    ctx: moderngl.Context, vertices: np.ndarray, indices: np.ndarray, mode: int
) -> GpuMesh:
    """The merged geometry as a :class:`GpuMesh`, so the resource manager's vertex-array
    helper binds it to a program like any mesh."""
    vbo = ctx.buffer(np.ascontiguousarray(vertices).tobytes())
    ibo = ctx.buffer(indices.tobytes())
    positions = vertices[:, 0:3].astype(np.float64)
    low, high = positions.min(axis=0), positions.max(axis=0)
    centre = (low + high) / 2.0
    radius = float(np.sqrt(((positions - centre) ** 2).sum(axis=1).max()))
    return GpuMesh(
        vbo,
        ibo,
        len(vertices),
        int(indices.size),
        mode,
        {},
        _tuple3(centre),
        radius,
        _tuple3(low),
        _tuple3(high),
    )


def _tuple3(values: Any) -> tuple[float, float, float]:
    return (float(values[0]), float(values[1]), float(values[2]))
