#version 330 core
// A shadow map's fragment stage (Frame.shading_program swaps it in for any material's
// own vertex stage): depth only, no colour; what an alpha-masked material cuts out
// (alpha_cutoff above 0) casts no shadow either, so leaves cast leaf-shaped shadows.
uniform sampler2D u_diffuse;
uniform bool u_use_diffuse;
uniform float u_alpha_cutoff;

in vec2 v_texcoord;
in vec4 v_colour;

void main() {
    if (u_alpha_cutoff > 0.0) {
        float alpha = v_colour.a;
        if (u_use_diffuse) {
            alpha *= texture(u_diffuse, v_texcoord).a;
        }
        if (alpha < u_alpha_cutoff) {
            discard;
        }
    }
}
