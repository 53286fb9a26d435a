#version 330 core
// Per-pixel lit, bump-mapped terrain.
#include "include/lighting.glsl"
#include "include/sun.glsl"

uniform sampler2D u_diffuse;
uniform sampler2D u_bump;
uniform vec3 u_ambient;
uniform float u_shininess;
uniform float u_specular;

in vec3 v_world_pos;
in vec3 v_normal;
in vec3 v_tangent;
in vec3 v_bitangent;
in vec2 v_texcoord;
in vec4 v_colour;
out vec4 f_colour;

void main() {
    vec4 albedo = texture(u_diffuse, v_texcoord) * v_colour;
    vec3 n = bumped_normal(u_bump, v_texcoord, v_normal, v_tangent, v_bitangent);
    vec3 lit = albedo.rgb * u_ambient
             + point_lights(albedo.rgb, n, v_world_pos, u_shininess, u_specular);
#ifdef SUN
    lit += sun_light(albedo.rgb, n, normalize(v_normal), v_world_pos, u_shininess, u_specular);
#endif
    f_colour = vec4(lit, albedo.a);
}
