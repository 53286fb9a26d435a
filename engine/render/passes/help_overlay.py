"""HelpOverlayPass: the controls, drawn over the finished frame while F1 says so."""

from __future__ import annotations

from typing import ClassVar

from engine.components import OverlayState
from engine.errors import PipelineError
from engine.render.frame import Frame
from engine.render.pass_base import RenderPass
from engine.render.text import TextRenderer, overlay_font_px

MARGIN = 16


class HelpOverlayPass(RenderPass):
    """Draw :attr:`OverlayState.help_lines` at the top left when ``help`` is on.

    Reads the first entity with an :class:`OverlayState`; with none (a headless still,
    say) it draws nothing, so naming it in any pipeline is harmless.
    """

    name = "help_overlay"
    after = ("skybox", "terrain", "water", "reflective")
    query = (OverlayState,)
    programs = ("text",)
    overlay: ClassVar[bool] = True  # drawn over the picture; not a scene pass to toggle

    def __init__(self) -> None:
        super().__init__()
        self.text: TextRenderer | None = None

    def render(self, frame: Frame) -> None:
        state = next((s for _, s in frame.world.query_one(OverlayState)), None)
        if state is None or not state.help or not state.help_lines:
            return
        size = overlay_font_px(frame.viewport[1], state.pixel_ratio)
        if self.text is None or self.text.size_px != size:
            self.release()
            if self.ctx is None or self.resources is None:
                raise PipelineError(f"render pass {self.name!r} drew before its setup()")
            self.text = TextRenderer(self.ctx, self.resources, size)
        margin = round(MARGIN * state.pixel_ratio)
        self.text.draw(frame.target, frame.viewport, state.help_lines, (margin, margin))

    def release(self) -> None:
        if self.text is not None:
            self.text.release()
            self.text = None
