"""LitMeshPass: everyday objects, textured or plain, lit by the scene's lights, instanced."""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from engine.components import Material, Mesh, Transform
from engine.render.frame import with_defines
from engine.render.instancing import InstancedMeshPass
from engine.render.pass_base import Phase

log = logging.getLogger(__name__)

# What a lit material gets for the uniforms it does not set.
DEFAULT_UNIFORMS: dict[str, Any] = {
    "u_ambient": (0.18, 0.18, 0.2),
    "u_shininess": 32.0,
    "u_specular": 0.25,
    # Model materials' variants (shaders/include/model_material*.glsl): UV set 1 as is.
    "u_texture_matrix1": tuple(np.eye(4, dtype=np.float32).ravel().tolist()),
}


class LitMeshPass(InstancedMeshPass):
    """Draw every transform + mesh + material entity that no pass marker claims.

    Base colour = vertex colour x the material's ``colour`` x its ``u_diffuse`` texture
    (if it names one); a ``u_bump`` texture is a tangent-space normal map. Lit per pixel by
    the scene's point lights with the tutorial's linear falloff and Blinn-Phong specular.
    Opaque materials draw in the opaque phase; a material with ``blend = true`` joins the
    transparent phase, its instances sorted back to front among every pass's translucent
    draws. Entities sharing a mesh and a material (colour aside) are one instanced draw.
    """

    name = "lit"
    phase = Phase.OPAQUE
    after = ("terrain",)  # big occluders first: fewer hidden fragments shaded
    query = (Transform, Mesh, Material)
    marker = None
    programs = ("lit",)
    receives_sun = True
    static_batching = True

    def batch_uniforms(self, components: tuple[Any, ...]) -> dict[str, Any]:
        material: Material = components[2]
        uniforms = {k: v for k, v in DEFAULT_UNIFORMS.items() if k not in material.uniforms}
        uniforms["u_use_diffuse"] = int("u_diffuse" in material.textures)
        uniforms["u_use_bump"] = int("u_bump" in material.textures)
        uniforms["u_alpha_cutoff"] = float(material.alpha_cutoff)
        return uniforms

    def program_for(self, material: Material) -> str:
        """The material's program, with ``NO_BUMP`` where it names no normal map.

        Without a bump map the fragment stage never reads the tangent frame, so the linker
        drops six varyings and the vertex stage's tangent arithmetic: on llvmpipe, where a
        frame of many small meshes is vertex-bound, 10,000 cubes draw in 0.83-0.92x the
        time, the same picture to the bit (issue 22).
        """
        if "u_bump" in material.textures:
            return material.program
        return with_defines(material.program, "NO_BUMP")
