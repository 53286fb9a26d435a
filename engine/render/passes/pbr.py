"""PbrPass: glTF's metallic-roughness materials lit by the sky, beside the lit pass.

A pass of its own, not the lit pass grown into it: lit is the tutorial's Blinn-Phong in the
engine's (sRGB) colour space, which the demo's look and its reference stills are made of,
and which another branch is optimising; physically based shading needs linear light,
image-based light, a tone map and a dozen texture units more, and a CPU renderer pays
for every instruction a shader holds whether a material uses it or not.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from engine.components import Material, Mesh, PbrSurface, Skybox, Transform
from engine.render.binding import DrawCall, set_uniform
from engine.render.frame import Frame
from engine.render.instancing import Batch, InstancedMeshPass, _View
from engine.render.pass_base import Phase

# Texture units of the image-based light: above a material's own, below the sun's (13).
IRRADIANCE_UNIT = 10
PREFILTERED_UNIT = 11
BRDF_UNIT = 12
FLAT_SKY = "cubemaps/flat"  # no sky in the scene: a grey cube (assets/cubemaps/flat), even light

DEFAULTS: dict[str, Any] = {
    "u_metallic": 1.0,  # glTF's defaults
    "u_roughness": 1.0,
    "u_normal_scale": 1.0,
    "u_occlusion_strength": 1.0,
    "u_emissive_linear": (0.0, 0.0, 0.0),
    "u_exposure": 1.0,
    "u_env_intensity": 1.0,
    # Model materials' variants (shaders/include/model_material*.glsl): UV set 1 as is.
    "u_texture_matrix1": tuple(np.eye(4, dtype=np.float32).ravel().tolist()),
}


class PbrPass(InstancedMeshPass):
    """Draw every PbrSurface part as instanced batches, in the opaque or transparent phase.

    The environment is the part's ``PbrSurface.environment`` cube map (a probe's
    ``probe:<entity>``) or else the scene's sky, turned as the sky is; its irradiance and
    prefiltered cubes come from the resource manager, which bakes them on first use and
    again when the cube map reloads or a probe redraws it.
    """

    name = "pbr"
    phase = Phase.OPAQUE
    after = ("terrain",)  # big occluders first: fewer hidden fragments shaded
    query = (Transform, Mesh, Material, PbrSurface)
    marker = PbrSurface
    programs = ("pbr",)
    receives_sun = True

    def batch_uniforms(self, components: tuple[Any, ...]) -> dict[str, Any]:
        material: Material = components[2]
        surface: PbrSurface = components[3]
        uniforms = {k: v for k, v in DEFAULTS.items() if k not in material.uniforms}
        uniforms["u_use_diffuse"] = int("u_diffuse" in material.textures)
        uniforms["u_use_bump"] = int("u_bump" in material.textures)
        uniforms["u_alpha_cutoff"] = float(material.alpha_cutoff)
        uniforms["_environment"] = surface.environment  # a batch key, not a uniform
        return uniforms

    def _draw(
        self, frame: Frame, view: _View, batch: Batch, base: int, count: int, depth: float
    ) -> DrawCall:
        call = super()._draw(frame, view, batch, base, count, depth)
        program = call.program
        if program is None or "u_prefiltered" not in program:
            return call  # a shadow map's or a debug view's stage: no light to sample
        name, rotation = environment_of(frame, str(batch.uniforms.get("_environment", "")))
        resources = frame.resources
        bakes, had_lut = resources.ibl_bakes, resources.has_brdf_lut
        maps = resources.environment(name)
        lut = resources.brdf_lut()
        if resources.ibl_bakes != bakes or not had_lut:
            restore_frame(frame)  # a bake drew into its own targets with its own state
        call.textures += [
            (maps.irradiance, IRRADIANCE_UNIT),
            (maps.prefiltered, PREFILTERED_UNIT),
            (lut, BRDF_UNIT),
        ]
        set_uniform(program, "u_irradiance", IRRADIANCE_UNIT, call)
        set_uniform(program, "u_prefiltered", PREFILTERED_UNIT, call)
        set_uniform(program, "u_brdf_lut", BRDF_UNIT, call)
        set_uniform(program, "u_prefiltered_lods", maps.lods, call)
        set_uniform(program, "u_env_rotation", rotation, call)
        return call


def environment_of(frame: Frame, chosen: str) -> tuple[str, float]:
    """The cube map that lights a batch, and how far it is turned about +Y (degrees)."""
    if chosen:
        return chosen, 0.0
    for _, skybox in frame.world.query_component(Skybox):
        return skybox.cubemap, float(skybox.rotation)
    return FLAT_SKY, 0.0


def restore_frame(frame: Frame) -> None:
    """Bind the frame's target again and forget its tracked state (after a bake)."""
    frame.target.use()
    if frame.gl_state is not None:
        frame.gl_state.forget()
