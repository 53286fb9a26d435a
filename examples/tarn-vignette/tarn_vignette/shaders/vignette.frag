#version 330 core
// Darken (or tint) the frame towards its corners: 0 at the centre, `strength` at the
// corners, starting at `radius` (a fraction of the centre-to-corner distance).
uniform vec2 u_viewport;
uniform vec3 u_colour;
uniform float u_strength;
uniform float u_radius;
uniform float u_softness;

in vec2 v_uv;
out vec4 f_colour;

void main() {
    float aspect = u_viewport.x / max(u_viewport.y, 1.0);
    vec2 p = (v_uv - 0.5) * 2.0 * vec2(aspect, 1.0);  // round, not stretched with the frame
    float d = length(p) / length(vec2(aspect, 1.0));  // 1 at the corners
    float a = u_strength * smoothstep(u_radius, u_radius + max(u_softness, 1e-3), d);
    f_colour = vec4(u_colour, a);
}
