#version 330 core
// Overlay text: positions arrive in pixels, top-left origin, like the layout code thinks.
uniform vec2 u_viewport;  // target size in pixels

in vec2 in_position;
in vec2 in_uv;
in vec4 in_colour;
out vec2 v_uv;
out vec4 v_colour;

void main() {
    vec2 ndc = vec2(in_position.x / u_viewport.x * 2.0 - 1.0,
                    1.0 - in_position.y / u_viewport.y * 2.0);
    v_uv = in_uv;
    v_colour = in_colour;
    gl_Position = vec4(ndc, 0.0, 1.0);
}
