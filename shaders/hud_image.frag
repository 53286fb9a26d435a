#version 330 core
// HUD images: drawn with text.vert (pixel positions, top-left origin); the tint in v_colour.
uniform sampler2D u_image;

in vec2 v_uv;
in vec4 v_colour;
out vec4 f_colour;

void main() {
    f_colour = texture(u_image, v_uv) * v_colour;
}
