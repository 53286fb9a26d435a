#version 330 core
// The split-sum BRDF table (Karis 2013): for n.v (x) and roughness (y), the scale (r) and
// bias (g) the specular environment is multiplied by: F0 * r + g. Made once per context.
#include "include/pbr_brdf.glsl"

in vec2 v_uv;
out vec4 f_colour;

void main() {
    float n_dot_v = max(v_uv.x, 1e-3);
    float alpha = v_uv.y * v_uv.y;
    vec3 v = vec3(sqrt(1.0 - n_dot_v * n_dot_v), 0.0, n_dot_v);
    vec3 n = vec3(0.0, 0.0, 1.0);
    float a = 0.0;
    float b = 0.0;
    const uint SAMPLES = 256u;
    for (uint i = 0u; i < SAMPLES; ++i) {
        vec3 h = importance_ggx(hammersley(i, SAMPLES), n, max(alpha, 1e-4));
        vec3 l = normalize(2.0 * dot(v, h) * h - v);
        float n_dot_l = max(l.z, 0.0);
        float n_dot_h = max(h.z, 0.0);
        float v_dot_h = max(dot(v, h), 0.0);
        if (n_dot_l > 0.0) {
            float vis = v_smith_ggx_correlated(n_dot_l, n_dot_v, max(alpha, 1e-4));
            // the estimator G_vis = V * 4 n.l v.h / n.h (V already holds 1 / (4 n.l n.v))
            float g_vis = vis * 4.0 * n_dot_l * v_dot_h / max(n_dot_h, 1e-4);
            float fc = pow(1.0 - v_dot_h, 5.0);
            a += (1.0 - fc) * g_vis;
            b += fc * g_vis;
        }
    }
    f_colour = vec4(a / float(SAMPLES), b / float(SAMPLES), 0.0, 1.0);
}
