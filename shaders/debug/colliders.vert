#version 330 core
// Debug view "colliders": collider outlines as world-space line segments, coloured.
uniform mat4 u_view;
uniform mat4 u_projection;

in vec3 in_position;
in vec3 in_colour;
out vec3 v_colour;

void main() {
    v_colour = in_colour;
    gl_Position = u_projection * u_view * vec4(in_position, 1.0);
}
