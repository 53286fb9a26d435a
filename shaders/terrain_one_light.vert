#version 330 core
// The terrain's vertex stage for exactly one light (see include/one_light.glsl).
#include "include/one_light.glsl"

uniform mat4 u_model;
uniform mat3 u_normal_matrix;
uniform mat4 u_view;
uniform mat4 u_projection;
uniform mat4 u_texture_matrix;

in vec3 in_position;
in vec3 in_normal;
in vec4 in_tangent;   // w = handedness: bitangent = cross(N, T) * w
in vec2 in_texcoord;

out vec2 v_texcoord;
out vec3 v_to_light;  // tangent space
out vec3 v_to_eye;    // tangent space
#ifdef SUN
uniform vec3 u_sun_direction;  // as include/sun.glsl has it: unit, toward the sun
out vec3 v_to_sun;    // tangent space
out vec3 v_world_pos;
out vec3 v_normal;
#endif

void main() {
    vec4 world = u_model * vec4(in_position, 1.0);
    vec3 n = normalize(u_normal_matrix * in_normal);
    vec3 t = normalize(mat3(u_model) * in_tangent.xyz);
    mat3 tbn = mat3(t, cross(n, t) * in_tangent.w, n);
    tangent_vectors(world.xyz, tbn, v_to_light, v_to_eye);
#ifdef SUN
    v_to_sun = u_sun_direction * tbn;
    v_world_pos = world.xyz;
    v_normal = n;
#endif
    v_texcoord = (u_texture_matrix * vec4(in_texcoord, 0.0, 1.0)).xy;
    gl_Position = u_projection * u_view * world;
}
