#version 330 core
// terrain.frag for exactly one light: the bump map's normal is lit in tangent space.
#include "include/one_light.glsl"
#include "include/sun.glsl"

uniform sampler2D u_diffuse;
uniform sampler2D u_bump;
uniform vec3 u_ambient;
uniform float u_shininess;
uniform float u_specular;

in vec2 v_texcoord;
in vec3 v_to_light;
in vec3 v_to_eye;
#ifdef SUN
in vec3 v_to_sun;
in vec3 v_world_pos;
in vec3 v_normal;
#endif
out vec4 f_colour;

void main() {
    vec4 albedo = texture(u_diffuse, v_texcoord);
    vec3 n = normalize(texture(u_bump, v_texcoord).rgb * 2.0 - 1.0);
    vec3 lit = albedo.rgb * u_ambient
             + one_point_light(albedo.rgb, n, v_to_light, v_to_eye, u_shininess, u_specular);
#ifdef SUN
    lit += sun_light_tangent(albedo.rgb, n, v_to_sun, v_to_eye, v_world_pos, normalize(v_normal),
                             u_shininess, u_specular);
#endif
    f_colour = vec4(lit, albedo.a);
}
