#version 330 core
// Translucent water: lit diffuse mixed with what it reflects, the cube map seen along
// reflect() or the scene mirrored in its plane (include/water_features.glsl).
// The water's own normal map ruffles the reflection (the tutorial's Further Work 1).
#include "include/lighting.glsl"
#include "include/sun.glsl"
#include "include/water_features.glsl"

uniform sampler2D u_diffuse;
uniform sampler2D u_bump;
uniform samplerCube u_cube;
uniform vec3 u_ambient;
uniform float u_shininess;
uniform float u_specular;
uniform float u_bumpiness;     // 0 = flat surface, 1 = the normal map at full strength

in vec3 v_world_pos;
in vec3 v_normal;
in vec3 v_tangent;
in vec3 v_bitangent;
in vec2 v_texcoord;
in vec4 v_colour;
out vec4 f_colour;

void main() {
    vec4 albedo = texture(u_diffuse, v_texcoord) * v_colour;
    vec3 flat_n = normalize(v_normal);
    vec3 bumped = bumped_normal(u_bump, v_texcoord, v_normal, v_tangent, v_bitangent);
    vec3 n = normalize(mix(flat_n, bumped, u_bumpiness));
    vec3 incident = normalize(v_world_pos - u_camera_pos);
    vec3 cube = texture(u_cube, reflect(incident, n)).rgb;
    vec3 reflection = reflected_colour(cube, ripple_normal(u_bump, v_texcoord, u_bumpiness).xy);
    vec3 lit = albedo.rgb * u_ambient
             + point_lights(albedo.rgb, n, v_world_pos, u_shininess, u_specular);
#ifdef SUN
    lit += sun_light(albedo.rgb, n, flat_n, v_world_pos, u_shininess, u_specular);
#endif
    f_colour = water_colour(lit, albedo.a, reflection, u_camera_pos - v_world_pos, n);
}
