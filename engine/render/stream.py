"""A vertex buffer rewritten every frame without making GL objects: orphan, then write.

Orphaning (glBufferData with no data) hands the driver's old storage to the GPU that
may still be reading it and gives us fresh storage to write, so the CPU never waits;
growing is the same call with a larger size. The buffer object, and so every vertex
array bound to it, stays the same for the life of the stream.
"""

from __future__ import annotations

import moderngl
import numpy as np

from engine.resources.vertex_arrays import VertexArrays

FIRST_BYTES = 64 * 1024


class StreamBuffer:
    """One dynamic vertex buffer in ``layout`` ("2f 2f 4f", attributes) and its arrays."""

    def __init__(self, ctx: moderngl.Context, layout: str, *attributes: str) -> None:
        self.buffer = ctx.buffer(reserve=FIRST_BYTES, dynamic=True)
        self.arrays = VertexArrays(ctx, [(self.buffer, layout, *attributes)])
        self.grown = 0  # times the storage grew (a test and the log read it)

    def write(self, vertices: np.ndarray) -> None:
        """Replace the contents with ``vertices`` (contiguous), growing by doubling."""
        nbytes = vertices.nbytes
        size = self.buffer.size
        if nbytes > size:
            while size < nbytes:
                size *= 2
            self.buffer.orphan(size)
            self.grown += 1
        else:
            self.buffer.orphan()
        if nbytes:
            self.buffer.write(vertices)

    def draw(self, program: moderngl.Program, first: int, vertices: int) -> None:
        """Draw ``vertices`` vertices from vertex ``first`` with ``program``."""
        self.arrays.get(program).render(vertices=vertices, first=first)

    def release(self) -> None:
        self.arrays.release()
        self.buffer.release()
