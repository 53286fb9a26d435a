#version 330 core
// Debug view "shadow_cascades": each surface tinted by the sun's cascade it falls in
// (red, green, blue, yellow; mixed where two blend; grey past the last), darkened where
// the sun's shadow maps say it is in shadow. Without a sun's maps: plain grey.
#include "include/sun.glsl"

in vec3 v_world_pos;
in vec3 v_normal;
out vec4 f_colour;

void main() {
    vec3 shade = vec3(0.5);
#ifdef SUN_SHADOWS
    const vec3 tints[5] = vec3[5](vec3(1.0, 0.3, 0.3), vec3(0.3, 1.0, 0.3),
                                  vec3(0.35, 0.45, 1.0), vec3(1.0, 0.9, 0.3), vec3(1.0));
    vec3 n = normalize(gl_FrontFacing ? v_normal : -v_normal);
    float cos_l = dot(n, u_sun_direction);
    vec2 at = shadow_cascade_at(v_world_pos);
    vec3 tint = vec3(0.6);
    if (at.x >= 0.0) {
        int i = int(at.x);
        tint = mix(tints[i], tints[i + 1], at.y);
    }
    float lit = cos_l > 0.0 ? sun_shadow(v_world_pos, n, cos_l) * cos_l : 0.0;
    shade = tint * (0.3 + 0.7 * lit);
#endif
    f_colour = vec4(shade, 1.0);
}
