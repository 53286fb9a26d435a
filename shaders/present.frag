#version 330 core
// Copy the offscreen frame to the window texel for texel (their sizes match), so what
// the window shows is exactly what a screenshot reads back from the offscreen frame.
uniform sampler2D u_frame;

out vec4 f_colour;

void main() {
    f_colour = vec4(texelFetch(u_frame, ivec2(gl_FragCoord.xy), 0).rgb, 1.0);
}
