"""LitTerrainPass: per-pixel point lighting of the heightmap, with a bump map.

A heightmap terrain is drawn in chunks (:mod:`engine.resources.terrain_chunks`): each
frame the chunks outside the view are dropped, the others get the coarsest level whose
error stays within the Terrain's ``max_pixel_error`` and are drawn nearest first, so the
depth test rejects hidden fragments before they are shaded. All of it is one draw call.
"""

from __future__ import annotations

from dataclasses import dataclass

import moderngl
import numpy as np

from engine.components import Material, Mesh, Terrain, Transform
from engine.render.binding import (
    DrawCall,
    apply_frame,
    apply_frame_lights,
    apply_material,
    material_state,
    prepare_draw,
    set_uniform,
)
from engine.render.frame import Frame
from engine.render.light_variants import LightVariants
from engine.render.pass_base import Phase
from engine.render.prepared import PreparedPass
from engine.render.terrain_lod import ChunkSelection, indices_for, pixel_scale, select_chunks
from engine.resources.manager import TerrainMesh


@dataclass
class TerrainFrameStats:
    """What the pass drew last frame, over every terrain: for the F3 overlay and benchmarks."""

    chunks: int = 0
    chunks_total: int = 0
    triangles: int = 0
    triangles_full: int = 0  # the same terrains drawn whole at full detail


class LitTerrainPass(PreparedPass):
    """Draw every Terrain entity opaque, lit by every Light (up to eight)."""

    name = "terrain"
    phase = Phase.OPAQUE
    # Back faces stay: seen from beyond the map's edge, low down, the edge's back faces
    # are what shows (the whole mesh draws them too); culling saved nothing measurable.
    query = (Transform, Mesh, Material, Terrain)
    programs = ("terrain", "terrain_one_light")

    def __init__(self) -> None:
        super().__init__()
        self.stats = TerrainFrameStats()
        self._variants = LightVariants()
        self._commands: moderngl.Buffer | None = None
        # Per entity: the key its last selection was made for, that selection and its bytes.
        self._selections: dict[int, tuple[bytes, ChunkSelection, bytes]] = {}

    def draws(self, frame: Frame) -> list[DrawCall]:
        stats = TerrainFrameStats()
        calls: list[DrawCall] = []
        seen: set[int] = set()
        for entity, (transform, mesh, material, terrain) in frame.world.query(*self.query):
            if mesh.kind != "heightmap":
                calls.append(prepare_draw(frame, transform, mesh, material, frame.lights))
                continue
            seen.add(entity)
            chunked = frame.resources.terrain(mesh)
            selection, payload = self._select(entity, frame, transform, chunked, terrain)
            calls.append(self._chunk_draw(frame, transform, material, chunked, selection, payload))
            stats.chunks += len(selection.chunks)
            stats.chunks_total += chunked.chunks.count
            stats.triangles += selection.triangles
            stats.triangles_full += chunked.chunks.full_detail_triangles()
        for gone in set(self._selections) - seen:
            del self._selections[gone]
        self.stats = stats
        return calls

    def _select(
        self,
        entity: int,
        frame: Frame,
        transform: Transform,
        chunked: TerrainMesh,
        terrain: Terrain,
    ) -> tuple[ChunkSelection, bytes]:
        """This frame's chunks and what the draw uploads for them (indirect commands, or
        indices without indirect draws), reused while camera, transform and knob stay."""
        model = transform.matrix()
        mvp = frame.view_projection() @ model
        scale = pixel_scale(frame.projection, frame.viewport[1])
        eye = np.linalg.solve(model, np.append(frame.camera_position, 1.0))[:3]
        key = b"".join(
            (
                np.asarray(mvp, np.float64).tobytes(),
                eye.astype(np.float64).tobytes(),
                # serial, not id(): a reloaded terrain may sit at the freed one's address
                np.array([scale, terrain.max_pixel_error, chunked.serial], np.float64).tobytes(),
            )
        )
        last = self._selections.get(entity)
        if last is not None and last[0] == key:
            return last[1], last[2]
        selection = select_chunks(chunked.chunks, mvp, eye, scale, terrain.max_pixel_error)
        if chunked.indirect:
            payload = selection.commands.tobytes()
        else:
            payload = indices_for(chunked.chunks, selection).tobytes()
        self._selections[entity] = (key, selection, payload)
        return selection, payload

    def _chunk_draw(
        self,
        frame: Frame,
        transform: Transform,
        material: Material,
        chunked: TerrainMesh,
        selection: ChunkSelection,
        payload: bytes,
    ) -> ChunkDraw:
        resources = frame.resources
        variant = self._variants.program_name(resources, material.program, len(frame.lights))
        name = frame.shading_program(material.program, variant)
        program = resources.program(name)
        call = ChunkDraw(
            program=program,
            state=material_state(material, self.state),
            chunk_vao=resources.mesh_vertex_array(chunked.gpu, name),
            chunks=len(selection.commands),
            payload=payload,
            rewritten=None if chunked.indirect else chunked.gpu.ibo,
            owner=self,
        )
        apply_frame(program, frame, call)
        apply_frame_lights(program, frame, call)
        set_uniform(program, "u_model", transform.matrix(), call)
        set_uniform(program, "u_normal_matrix", transform.normal_matrix(), call)
        apply_material(program, material, frame, into=call)
        return call

    def commands_buffer(self, ctx: moderngl.Context, size: int) -> moderngl.Buffer:
        """The pass's indirect-command buffer, grown to hold ``size`` bytes and orphaned, so
        rewriting it never waits for a draw still reading the last frame's commands."""
        if self._commands is None or self._commands.size < size:
            if self._commands is not None:
                self._commands.release()
            self._commands = ctx.buffer(reserve=max(size, 1024), dynamic=True)
        else:
            self._commands.orphan(self._commands.size)
        return self._commands

    def release(self) -> None:
        if self._commands is not None:
            self._commands.release()
            self._commands = None
        self._selections.clear()
        super().release()


@dataclass
class ChunkDraw(DrawCall):
    """A terrain's prepared draw: uniforms, textures and state as any draw, then its chunks
    in one call (``vao`` stays None, so the plain draw draws nothing itself)."""

    chunk_vao: moderngl.VertexArray | None = None
    chunks: int = 0
    payload: bytes = b""  # the indirect commands, or the frame's indices for ``rewritten``
    rewritten: moderngl.Buffer | None = None  # None: indirect draws; else indices to fill
    owner: LitTerrainPass | None = None  # holds the indirect-command buffer

    def submit(self, frame: Frame) -> None:
        super().submit(frame)
        if self.chunks == 0 or self.chunk_vao is None:
            return
        frame.counters.draw_calls += 1
        if self.rewritten is None:
            assert self.owner is not None
            buffer = self.owner.commands_buffer(frame.ctx, len(self.payload))
            buffer.write(self.payload)
            self.chunk_vao.render_indirect(buffer, moderngl.TRIANGLES, count=self.chunks)
        else:
            self.rewritten.write(self.payload)
            self.chunk_vao.render(moderngl.TRIANGLES, vertices=len(self.payload) // 4)
