"""ColliderWireframesPass: the colliders debug view, every collider's outline over the
picture (F4, ``render --debug-view colliders``)."""

from __future__ import annotations

import moderngl
import numpy as np

from engine.physics.scene import physics_scene
from engine.render.binding import apply_frame
from engine.render.collider_lines import outline
from engine.render.frame import Frame
from engine.render.pass_base import Phase, RenderPass
from engine.render.state import ALPHA_BLEND, RenderState

VIEW = "colliders"


class ColliderWireframesPass(RenderPass):
    """In the ``colliders`` debug view, draw each collider as lines: solid ones green,
    triggers yellow, those touching something this step red. Drawn over the scene (no
    depth test: a collider inside its mesh, or behind a hill, still shows), writing no
    depth; one draw of one buffer, rewritten (orphaned) each frame."""

    name = "collider_wireframes"
    phase = Phase.OVERLAY
    state = RenderState(depth_test=False, depth_write=False, blend=ALPHA_BLEND)
    programs = ("debug/colliders",)

    def __init__(self) -> None:
        super().__init__()
        self._buffer: moderngl.Buffer | None = None
        self._vao: moderngl.VertexArray | None = None

    def render(self, frame: Frame) -> None:
        if frame.debug_view != VIEW:
            return
        scene = physics_scene(frame.world)
        scene.refresh()
        contacts = scene.contacts
        touching = {int(e) for e in contacts.a} | {int(e) for e in contacts.b}
        ends, colours = outline(scene.colliders, touching)
        if ends.shape[0] == 0:
            return
        data = np.ascontiguousarray(np.hstack([ends, colours]), dtype="f4")
        program = frame.resources.program("debug/colliders")
        ctx = frame.resources.ctx
        if self._buffer is None or self._buffer.size < data.nbytes:
            self.release()
            self._buffer = ctx.buffer(reserve=max(data.nbytes, 1 << 16), dynamic=True)
            self._vao = ctx.vertex_array(
                program, [(self._buffer, "3f 3f", "in_position", "in_colour")]
            )
        else:
            self._buffer.orphan()
        assert self._buffer is not None
        self._buffer.write(data.tobytes())
        apply_frame(program, frame)
        frame.apply_state(self.state)
        assert self._vao is not None
        self._vao.render(mode=ctx.LINES, vertices=ends.shape[0])
        frame.counters.draw_calls += 1

    def release(self) -> None:
        for obj in (self._vao, self._buffer):
            if obj is not None:
                obj.release()
        self._vao = self._buffer = None
