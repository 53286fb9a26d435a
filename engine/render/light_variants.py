"""One-light program variants: a lit program ``name`` may come with ``name_one_light``.

A CPU renderer (llvmpipe) pays for a shader's light loop body even when it runs no
iteration, and for every light an unrolled shader could have; so a program written for
exactly one light, with the light and eye vectors turned into tangent space per vertex,
shades a pixel about twice as fast. A pass asks :class:`LightVariants` which program to
draw with; the variant is used only when the frame has exactly one light and its files
``name_one_light.vert`` and ``name_one_light.frag`` exist.
"""

from __future__ import annotations

from engine.resources.manager import ResourceManager

ONE_LIGHT_SUFFIX = "_one_light"


class LightVariants:
    """Remembers, per program name, whether a one-light variant exists (looked up once)."""

    def __init__(self) -> None:
        self._variants: dict[str, str | None] = {}

    def program_name(self, resources: ResourceManager, name: str, light_count: int) -> str:
        """The program to draw ``name``'s material with when the frame has ``light_count``
        point lights (the variants light the sun too, include/sun.glsl)."""
        if light_count != 1:
            return name
        if name not in self._variants:
            variant = name + ONE_LIGHT_SUFFIX
            stages = (
                resources.shader_path(variant + ".vert"),
                resources.shader_path(variant + ".frag"),
            )
            self._variants[name] = variant if all(stages) else None
        return self._variants[name] or name
