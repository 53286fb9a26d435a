"""Quads rewritten every frame without making GL objects: orphan, then write.

Orphaning (glBufferData with no data) hands the driver's old storage to the GPU that
may still be reading it and gives us fresh storage to write, so the CPU never waits;
growing is the same call with a larger size. The buffer objects, and so every vertex
array bound to them, stay the same for the life of the stream.
"""

from __future__ import annotations

import moderngl
import numpy as np

from engine.resources.vertex_arrays import VertexArrays

FIRST_QUADS = 1024
FIRST_BYTES = 64 * 1024
# Two triangles a quad over its four corners (top-left, top-right, bottom-right,
# bottom-left): four vertices to shade instead of six, a third less vertex work.
_QUAD = np.array([0, 1, 2, 0, 2, 3], np.uint32)


def quad_indices(count: int) -> np.ndarray:
    """Indices of ``count`` quads of four vertices each, six a quad."""
    return (np.arange(count, dtype=np.uint32)[:, None] * 4 + _QUAD).reshape(-1)


class QuadStream:
    """One dynamic vertex buffer of quads (four vertices each) and its index buffer.

    ``layout`` is the vertex format and attribute names; :meth:`write` replaces the
    quads, :meth:`draw` draws a run of them with a program.
    """

    def __init__(self, ctx: moderngl.Context, layout: str, *attributes: str) -> None:
        self.capacity = FIRST_QUADS
        self.vertex_buffer = ctx.buffer(reserve=FIRST_BYTES, dynamic=True)
        self.index_buffer = ctx.buffer(quad_indices(self.capacity))
        self.arrays = VertexArrays(
            ctx, [(self.vertex_buffer, layout, *attributes)], self.index_buffer
        )
        self.grown = 0  # times the storage grew (tests and the log read it)

    def write(self, vertices: np.ndarray) -> None:
        """Replace the quads with ``vertices`` (contiguous, four a quad)."""
        quads = vertices.shape[0] // 4
        if quads > self.capacity:
            while self.capacity < quads:
                self.capacity *= 2
            self.index_buffer.orphan(self.capacity * 6 * 4)  # same object, larger storage
            self.index_buffer.write(quad_indices(self.capacity))
            self.grown += 1
        if vertices.nbytes > self.vertex_buffer.size:
            self.vertex_buffer.orphan(max(vertices.nbytes, 2 * self.vertex_buffer.size))
        else:
            self.vertex_buffer.orphan()
        if vertices.nbytes:
            self.vertex_buffer.write(vertices)

    def draw(self, program: moderngl.Program, first: int, quads: int) -> None:
        """Draw ``quads`` quads from quad ``first`` with ``program``."""
        self.arrays.get(program).render(vertices=6 * quads, first=6 * first)

    def release(self) -> None:
        self.arrays.release()
        self.vertex_buffer.release()
        self.index_buffer.release()
