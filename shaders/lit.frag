#version 330 core
// Everyday objects: a base colour (vertex colour x instance colour, times an optional
// texture), an optional tangent-space normal map, lit by the scene's point lights with
// the tutorial's falloff and Blinn-Phong specular. Alpha below u_alpha_cutoff is cut
// out (glTF's "mask"); blending is the draw's render state, not the shader's business.
#include "include/lighting.glsl"
#include "include/model_material.glsl"
#include "include/sun.glsl"

uniform sampler2D u_diffuse;
uniform sampler2D u_bump;
uniform bool u_use_diffuse;   // false: colour only, no texture fetch
uniform bool u_use_bump;      // false: the interpolated normal
uniform vec3 u_ambient;
uniform float u_shininess;
uniform float u_specular;
uniform float u_alpha_cutoff;

in vec3 v_world_pos;
in vec3 v_normal;
in vec3 v_tangent;
in vec3 v_bitangent;
in vec2 v_texcoord;
in vec4 v_colour;
flat in float v_handedness;
out vec4 f_colour;

void main() {
    vec4 albedo = v_colour;
    if (u_use_diffuse) {
        albedo *= texture(u_diffuse, model_uv(u_diffuse_uv, v_texcoord));
    }
    if (albedo.a < u_alpha_cutoff) {
        discard;
    }
#ifdef NO_BUMP
    // No normal map (the lit pass's choice): the tangent frame is never read, so the
    // linker drops its varyings and the vertex stage's tangent arithmetic.
    vec3 n = normalize(v_normal);
#else
    vec2 bump_uv = model_uv(u_bump_uv, v_texcoord);
    vec3 n = u_use_bump ? bumped_normal(u_bump, bump_uv, v_normal, v_tangent, v_bitangent)
                        : normalize(v_normal);
#endif
    if (gl_FrontFacing != (v_handedness > 0.0)) {
        n = -n;  // a double-sided surface seen from behind is lit on that side
    }
    vec3 lit = albedo.rgb * u_ambient
             + point_lights(albedo.rgb, n, v_world_pos, max(u_shininess, 1.0), u_specular);
#ifdef SUN
    vec3 face_n = normalize(gl_FrontFacing != (v_handedness > 0.0) ? -v_normal : v_normal);
    lit += sun_light(albedo.rgb, n, face_n, v_world_pos, max(u_shininess, 1.0), u_specular);
#endif
    f_colour = vec4(model_shade(albedo.rgb, lit, v_texcoord), albedo.a);
}
