#version 330 core
// One mip of the prefiltered specular environment: the radiance GGX importance samples
// of u_roughness bring to each direction (n = v = r, Karis 2013). Each sample reads the
// source's mip whose texel matches the sample's solid angle, so few samples do not alias.
#include "include/pbr_brdf.glsl"
#include "include/cube_face.glsl"

uniform samplerCube u_source;
uniform float u_roughness;
uniform float u_source_size;  // texels a side of the source's level 0
uniform int u_samples;
uniform bool u_source_srgb;
in vec2 v_uv;
out vec4 f_colour;

void main() {
    vec3 n = cube_face_direction(v_uv);
    float alpha = u_roughness * u_roughness;
    if (u_roughness <= 0.0) {
        vec3 c = textureLod(u_source, n, 0.0).rgb;
        f_colour = vec4(u_source_srgb ? srgb_to_linear(c) : c, 1.0);
        return;
    }
    float texel = 4.0 * PI / (6.0 * u_source_size * u_source_size);
    vec3 total = vec3(0.0);
    float weight = 0.0;
    for (int i = 0; i < u_samples; ++i) {
        vec3 h = importance_ggx(hammersley(uint(i), uint(u_samples)), n, alpha);
        vec3 l = normalize(2.0 * dot(n, h) * h - n);
        float n_dot_l = dot(n, l);
        if (n_dot_l > 0.0) {
            float n_dot_h = max(dot(n, h), 0.0);
            float pdf = d_ggx(n_dot_h, alpha) * 0.25;  // n = v: pdf(h) n.h / (4 v.h)
            float solid = 1.0 / (float(u_samples) * pdf + 1e-4);
            float lod = max(0.5 * log2(solid / texel) + 1.0, 0.0);
            vec3 c = textureLod(u_source, l, lod).rgb;
            c = u_source_srgb ? srgb_to_linear(c) : c;
            total += c * n_dot_l;
            weight += n_dot_l;
        }
    }
    f_colour = vec4(total / max(weight, 1e-4), 1.0);
}
