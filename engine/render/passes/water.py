"""ReflectiveWaterPass: translucent water reflecting its cube map, or the scene itself."""

from __future__ import annotations

from dataclasses import dataclass, fields

import moderngl
import numpy as np

from engine.components import Material, Mesh, Transform, Water
from engine.render.binding import DrawCall, prepare_draw, set_uniform
from engine.render.frame import Frame
from engine.render.light_variants import LightVariants
from engine.render.pass_base import Phase
from engine.render.prepared import PreparedPass
from engine.render.reflections import (
    REFLECTION_PREFIX,
    depth_key,
    fresnel_f0,
    reflection_groups,
)

# Texture units of the pictures other passes draw, above any material's own textures.
REFLECTION_UNIT = 14
DEPTH_UNIT = 15
# The defines of shaders/include/water_features.glsl, in the order a program name lists them.
FEATURES = ("WATER_FRESNEL", "WATER_REFLECTION", "WATER_SHORE")


def with_features(program: str, reflection: bool, fresnel: bool, shore: bool) -> str:
    """The water program compiled with just the features a draw uses (``water#WATER_...``):
    a feature that is off costs nothing, not even a branch."""
    chosen = [
        define for define, on in zip(FEATURES, (fresnel, reflection, shore), strict=True) if on
    ]
    return f"{program}#{','.join(chosen)}" if chosen else program


class ReflectiveWaterPass(PreparedPass):
    """Draw Water entities in the transparent phase, alpha-blended.

    Each draw carries its distance from the eye; the pipeline sorts the transparent
    phase's draws of every pass together, farthest first, so nearer translucent
    surfaces blend over farther ones. With exactly one light a material's program is
    swapped for its one-light variant where one exists (``water`` -> ``water_one_light``:
    about 0.83 of the cost on llvmpipe, the same picture; see light_variants.py).

    What other passes drew for this frame is read through the resource manager: the
    planar reflection pass's ``reflection:<water>`` target (a Water with
    ``planar_reflection``) and the scene depth pass's ``depth:<size>`` copy (soft
    shores). Each is used only if it was drawn for this very frame, so switching either
    pass off falls back to the cube map and a hard shore, and a view of its own (a
    probe's face) never reads the player's reflection.
    """

    name = "water"
    phase = Phase.TRANSPARENT
    query = (Transform, Mesh, Material, Water)
    programs = (
        "water",
        "water_one_light",
        "water#WATER_FRESNEL,WATER_REFLECTION,WATER_SHORE",
        "water_one_light#WATER_FRESNEL,WATER_REFLECTION,WATER_SHORE",
    )

    def __init__(self) -> None:
        super().__init__()
        self._variants = LightVariants()

    def draws(self, frame: Frame) -> list[DrawCall]:
        if frame.view_name.startswith(REFLECTION_PREFIX) or frame.shadow_caster:
            return []  # a water's mirrored view draws no translucent phase: nothing to prepare
        eye = frame.camera_position
        calls: list[DrawCall] = []
        lights = len(frame.lights)
        resources = frame.resources
        rows = frame.world.query(*self.query)
        planar = any(row[1][3].planar_reflection for row in rows)
        groups = reflection_groups(frame.world) if planar else {}
        depth = depth_key(frame.viewport)
        for entity, (transform, mesh, material, water) in rows:
            reflection = None
            if entity in groups:
                reflection = resources.drawn_for(groups[entity][0], frame)
            shore = water.shore_depth > 0.0
            uniforms = {
                "u_distortion": float(water.distortion),
                "u_fresnel_f0": fresnel_f0(float(water.ior)),
                "u_shore_depth": max(float(water.shore_depth), 1e-6),
                "u_reflection": REFLECTION_UNIT,
                "u_scene_depth": DEPTH_UNIT,
            }
            name = self._variants.program_name(resources, material.program, lights)
            name = with_features(name, reflection is not None, water.fresnel, shore)
            name = frame.shading_program(material.program, name, sun=True)
            prepared = prepare_draw(
                frame,
                transform,
                mesh,
                material,
                frame.lights,
                uniforms,
                program_name=name,
                sun=True,
            )
            call = WaterDraw(**{f.name: getattr(prepared, f.name) for f in fields(DrawCall)})
            call.depth_key = depth if shore else None
            if reflection is not None:
                call.textures.append((reflection.colour, REFLECTION_UNIT))
            call.depth = float(np.linalg.norm(transform.position - eye))
            calls.append(call)
        return calls


@dataclass
class WaterDraw(DrawCall):
    """A water draw that finds its view's depth copy when it is submitted: the copy is
    made after every pass prepared (at the end of the background phase)."""

    depth_key: str | None = None  # soft shores: where the view's depth copy would be

    def submit(self, frame: Frame) -> None:
        copy = None
        if self.depth_key is not None:
            copy = frame.resources.drawn_for(self.depth_key, frame)
        if self.program is not None:
            set_uniform(self.program, "u_use_shore", int(copy is not None))
        if copy is not None:
            assert isinstance(copy.depth, moderngl.Texture)  # scene_depth copies into a texture
            copy.depth.use(DEPTH_UNIT)
        super().submit(frame)
