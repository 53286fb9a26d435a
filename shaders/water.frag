#version 330 core
// Translucent water: lit diffuse mixed with the cube map seen along reflect().
// The water's own normal map ruffles the reflection (the tutorial's Further Work 1).
#include "include/lighting.glsl"

uniform sampler2D u_diffuse;
uniform sampler2D u_bump;
uniform samplerCube u_cube;
uniform vec3 u_ambient;
uniform float u_shininess;
uniform float u_specular;
uniform float u_reflectivity;  // 0 = only the lit texture, 1 = a perfect mirror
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
    vec3 reflection = texture(u_cube, reflect(incident, n)).rgb;
    vec3 lit = albedo.rgb * u_ambient
             + point_lights(albedo.rgb, n, v_world_pos, u_shininess, u_specular);
    vec3 colour = mix(lit, reflection, u_reflectivity);
    // The more mirror-like, the less of the ground below shows through.
    float alpha = mix(albedo.a, 1.0, u_reflectivity * 0.5);
    f_colour = vec4(colour, alpha);
}
