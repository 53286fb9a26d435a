#version 330 core
// water.frag for exactly one light: the ruffled normal is built and lit in tangent space
// and turned into the world only for the reflection and the Fresnel term.
#include "include/one_light.glsl"
#include "include/sun.glsl"
#include "include/water_features.glsl"

uniform sampler2D u_diffuse;
uniform sampler2D u_bump;
uniform samplerCube u_cube;
uniform vec3 u_ambient;
uniform float u_shininess;
uniform float u_specular;
uniform float u_bumpiness;     // 0 = flat surface, 1 = the normal map at full strength

in vec2 v_texcoord;
in vec4 v_colour;
in vec3 v_to_light;
in vec3 v_to_eye;
in vec3 v_incident;
in vec3 v_tangent;
in vec3 v_bitangent;
in vec3 v_normal;
out vec4 f_colour;

void main() {
    vec4 albedo = texture(u_diffuse, v_texcoord) * v_colour;
    vec3 n = ripple_normal(u_bump, v_texcoord, u_bumpiness);
    // reflect() needs a unit normal, not a unit incident: the cube map takes any length.
    vec3 world_n = mat3(v_tangent, v_bitangent, v_normal) * n;
    vec3 cube = texture(u_cube, reflect(v_incident, world_n)).rgb;
    vec3 reflection = reflected_colour(cube, n.xy);
    vec3 lit = albedo.rgb * u_ambient
             + one_point_light(albedo.rgb, n, v_to_light, v_to_eye, u_shininess, u_specular);
#ifdef SUN
    lit += sun_light(albedo.rgb, normalize(world_n), normalize(v_normal), u_camera_pos + v_incident,
                     u_shininess, u_specular);
#endif
    f_colour = water_colour(lit, albedo.a, reflection, -v_incident, world_n);
}
