#version 330 core
// Diffuse irradiance of the environment: the cosine-weighted mean over the hemisphere
// about each direction (divided by pi already: the shader multiplies by albedo alone).
// Reads a small mip of the source (16 texels a side): the integral is smooth, so a
// 16 x 8 grid of directions suffices (tools/bench_models.py: 64 x 32 cost 4x for no change
// a furnace or the spheres' picture shows).
#include "include/pbr_brdf.glsl"
#include "include/cube_face.glsl"

uniform samplerCube u_source;
uniform float u_source_lod;
uniform bool u_source_srgb;  // an 8-bit sky holds sRGB values: decode to linear light
in vec2 v_uv;
out vec4 f_colour;

void main() {
    vec3 n = cube_face_direction(v_uv);
    vec3 up = abs(n.y) < 0.999 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
    vec3 tx = normalize(cross(up, n));
    vec3 ty = cross(n, tx);
    vec3 total = vec3(0.0);
    float weight = 0.0;
    const int PHI = 16;
    const int THETA = 8;
    for (int i = 0; i < PHI; ++i) {
        float phi = 2.0 * PI * (float(i) + 0.5) / float(PHI);
        for (int j = 0; j < THETA; ++j) {
            float theta = 0.5 * PI * (float(j) + 0.5) / float(THETA);
            vec3 d = sin(theta) * (cos(phi) * tx + sin(phi) * ty) + cos(theta) * n;
            vec3 c = textureLod(u_source, d, u_source_lod).rgb;
            c = u_source_srgb ? srgb_to_linear(c) : c;
            float w = cos(theta) * sin(theta);
            total += c * w;
            weight += w;
        }
    }
    f_colour = vec4(total / weight, 1.0);
}
