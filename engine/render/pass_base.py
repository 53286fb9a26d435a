"""The render-pass contract: a name, ordering constraints, a query, setup/render/release."""

from __future__ import annotations

from typing import ClassVar

import moderngl

from engine.render.frame import Frame
from engine.resources.manager import ResourceManager


class RenderPass:
    """One step of the frame. Subclasses set ``name`` and override :meth:`render`.

    ``after`` / ``before`` name passes this one must follow or precede when both are in
    the pipeline; ``query`` lists the component types it consumes; ``programs`` the shader
    programs it needs, compiled at :meth:`setup` so a broken shader fails at start-up.
    """

    name: ClassVar[str] = ""
    after: ClassVar[tuple[str, ...]] = ()
    before: ClassVar[tuple[str, ...]] = ()
    query: ClassVar[tuple[type, ...]] = ()
    programs: ClassVar[tuple[str, ...]] = ()

    def __init__(self) -> None:
        self.enabled = True
        self.ctx: moderngl.Context | None = None
        self.resources: ResourceManager | None = None

    def setup(self, ctx: moderngl.Context, resources: ResourceManager) -> None:
        self.ctx = ctx
        self.resources = resources
        for program in self.programs:
            resources.program(program)

    def prepare(self, frame: Frame) -> None:
        """Do this frame's CPU work (queries, sorting, uniform packing) before any pass draws.

        The pipeline calls every enabled pass's ``prepare`` first, then every ``render``.
        Optional: a pass that does all its work in ``render`` still works.
        """

    def render(self, frame: Frame) -> None:
        raise NotImplementedError

    def release(self) -> None:
        """Release GL objects the pass made itself; shared resources belong to the manager."""


def is_overlay(render_pass: type[RenderPass] | RenderPass) -> bool:
    """Overlay passes draw over the finished picture; number keys do not toggle them."""
    return bool(getattr(render_pass, "overlay", False))
