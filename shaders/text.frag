#version 330 core
// The atlas holds glyph coverage in red; the background box samples its solid cell.
uniform sampler2D u_atlas;

in vec2 v_uv;
in vec4 v_colour;
out vec4 f_colour;

void main() {
    float coverage = texture(u_atlas, v_uv).r;
    f_colour = vec4(v_colour.rgb, v_colour.a * coverage);
}
