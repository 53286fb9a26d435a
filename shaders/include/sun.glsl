// The sun: a directional light with cascaded shadow maps (engine/render/passes/sun_shadows.py).
// All of it is compiled in only with #define SUN (SUN_SHADOWS adds the maps): a program
// for a scene without a sun holds none of it. A fragment stage adds one line,
//   lit += sun_light(albedo, n, face_normal, world_pos, shininess, specular);
// Filtering: percentage-closer with the hardware's comparison sampler (sampler2DShadow),
// each fetch a bilinear blend of four compared texels. SUN_SOFT_SHADOWS takes 2x2 such
// taps half a texel apart: a smooth tent over 3x3 texels for four fetches; without it one
// fetch (the default on CPU renderers, where each fetch costs: 1.2x the terrain pass
// against 1.9x for four, tools/bench_shadows.py). A grid, not a Poisson disc: a disc needs
// a per-pixel rotation to hide its pattern, noise that crawls as the camera moves.
// Bias: the look-up point moves out along the surface's own normal by u_shadow_bias.z
// texels times sin(angle to the sun) (normal offset, which removes acne at grazing sun),
// and its depth moves toward the light by u_shadow_bias.x texels plus u_shadow_bias.y
// texels per unit of slope (tan of that angle, capped): in texels of the cascade, so one
// setting suits every cascade. Both are small enough that nothing lifts off the ground.
#ifdef SUN
#include "lights.glsl"

uniform vec3 u_sun_direction;  // unit, toward the sun
uniform vec3 u_sun_colour;     // colour x intensity

#ifdef SUN_SHADOWS
const int MAX_CASCADES = 4;
uniform sampler2DShadow u_shadow_map;         // the atlas of every cascade, compared "<="
uniform mat3 u_shadow_light;                  // world -> the sun's frame (a rotation)
uniform vec4 u_shadow_scale[MAX_CASCADES];    // the sun's frame -> (u, v, depth) in a
uniform vec4 u_shadow_offset[MAX_CASCADES];   // cascade's tile: scale, then offset
uniform vec4 u_shadow_cascade[MAX_CASCADES];  // texel (world units), 1/depth range, far split
uniform vec4 u_shadow_rect[MAX_CASCADES];     // the tile in atlas uv, shrunk by the kernel
uniform vec4 u_shadow_view_z;                 // the player's view row: depth = -dot(row, p)
uniform vec4 u_shadow_params;                 // cascades, blend share, atlas texel u, v
uniform vec3 u_shadow_bias;                   // depth, slope, normal offset: texels
uniform bool u_shadows_off;                   // the material's receive_shadows = false

// The cascade holding world_pos (x, -1 past the last) and the weight of the next (y).
vec2 shadow_cascade_at(vec3 world_pos) {
    float depth = -dot(u_shadow_view_z, vec4(world_pos, 1.0));
    int count = int(u_shadow_params.x);
    vec3 splits = vec3(u_shadow_cascade[0].z, u_shadow_cascade[1].z, u_shadow_cascade[2].z);
    int i = min(int(dot(step(splits, vec3(depth)), vec3(1.0))), count - 1);
    float far_split = u_shadow_cascade[i].z;
    if (depth > far_split) {
        return vec2(-1.0, 0.0);
    }
    float near_split = i == 0 ? 0.0 : u_shadow_cascade[max(i - 1, 0)].z;
    float start = far_split - (far_split - near_split) * u_shadow_params.y;
    return vec2(float(i), clamp((depth - start) / max(far_split - start, 1e-4), 0.0, 1.0));
}

// 1 lit .. 0 shadowed by cascade i. light_pos and light_normal are in the sun's frame
// (every cascade shares it: an orthographic map is a scale and an offset of it), cos_l is
// the cosine between the face and the sun.
float shadow_in(int i, vec3 light_pos, vec3 light_normal, float cos_l) {
    vec4 cascade = u_shadow_cascade[i];
    float sin_l = sqrt(max(1.0 - cos_l * cos_l, 0.0));
    vec3 p = light_pos + light_normal * (u_shadow_bias.z * cascade.x * sin_l);
    vec3 s = p * u_shadow_scale[i].xyz + u_shadow_offset[i].xyz;
    float slope = min(sin_l / max(cos_l, 1e-3), 8.0);
    s.z -= (u_shadow_bias.x + u_shadow_bias.y * slope) * cascade.x * cascade.y;
    vec4 rect = u_shadow_rect[i];
#ifdef SUN_SOFT_SHADOWS
    vec2 d = 0.5 * u_shadow_params.zw;
    float lit = texture(u_shadow_map, vec3(clamp(s.xy + vec2(-d.x, -d.y), rect.xy, rect.zw), s.z));
    lit += texture(u_shadow_map, vec3(clamp(s.xy + vec2(d.x, -d.y), rect.xy, rect.zw), s.z));
    lit += texture(u_shadow_map, vec3(clamp(s.xy + vec2(-d.x, d.y), rect.xy, rect.zw), s.z));
    lit += texture(u_shadow_map, vec3(clamp(s.xy + vec2(d.x, d.y), rect.xy, rect.zw), s.z));
    return 0.25 * lit;
#else
    return texture(u_shadow_map, vec3(clamp(s.xy, rect.xy, rect.zw), s.z));
#endif
}

// 1 lit .. 0 shadowed; blended into the next cascade over the last share of each, and
// faded out over the last share of the last, so no seam and no hard edge shows. With
// SUN_SOFT_SHADOWS the two cascades are both looked up and mixed; without, each pixel of
// the band looks up one of them, the next with the blend's weight (a fixed interleaved-
// gradient dither): a CPU renderer runs both sides of every branch, so a second look-up
// would cost every pixel, not only the band's.
float sun_shadow(vec3 world_pos, vec3 normal, float cos_l) {
    if (u_shadows_off) {
        return 1.0;
    }
    vec2 at = shadow_cascade_at(world_pos);
    if (at.x < 0.0) {
        return 1.0;
    }
    int i = int(at.x);
    bool last = i + 1 >= int(u_shadow_params.x);
    vec3 light_pos = u_shadow_light * world_pos;
    vec3 light_normal = u_shadow_light * normal;
#ifdef SUN_SOFT_SHADOWS
    float lit = shadow_in(i, light_pos, light_normal, cos_l);
    if (at.y > 0.0) {
        float next = last ? 1.0 : shadow_in(i + 1, light_pos, light_normal, cos_l);
        lit = mix(lit, next, at.y);
    }
    return lit;
#else
    float dither = fract(52.9829189 * fract(dot(gl_FragCoord.xy, vec2(0.06711056, 0.00583715))));
    bool next = !last && dither < at.y;
    float lit = shadow_in(next ? i + 1 : i, light_pos, light_normal, cos_l);
    return last ? mix(lit, 1.0, at.y) : lit;
#endif
}
#endif

// The sun's Lambert diffuse and Blinn-Phong specular on albedo, shadowed. n is the
// shading normal (bump-mapped), face_normal the surface's own, facing the viewer's side.
vec3 sun_light(vec3 albedo, vec3 n, vec3 face_normal, vec3 world_pos, float shininess,
               float specular) {
    float lambert = max(dot(n, u_sun_direction), 0.0);
    float cos_l = dot(face_normal, u_sun_direction);
    if (lambert <= 0.0 || cos_l <= 0.0) {
        return vec3(0.0);  // facing away: its own shadow
    }
    vec3 half_dir = normalize(u_sun_direction + normalize(u_camera_pos - world_pos));
    float spec = pow(max(dot(half_dir, n), 0.0), shininess);
    float lit = 1.0;
#ifdef SUN_SHADOWS
    lit = sun_shadow(world_pos, face_normal, cos_l);
#endif
    return (albedo * lambert + vec3(spec * specular)) * u_sun_colour * lit;
}

// The same for the one-light programs, which light in the surface's tangent frame: n,
// to_sun (unit) and to_eye (as interpolated) in that frame, whose +Z is the face's
// normal; world_pos and face_normal (world) place the shadow look-up.
vec3 sun_light_tangent(vec3 albedo, vec3 n, vec3 to_sun, vec3 to_eye, vec3 world_pos,
                       vec3 face_normal, float shininess, float specular) {
    vec3 l = normalize(to_sun);
    float lambert = max(dot(n, l), 0.0);
    if (lambert <= 0.0 || l.z <= 0.0) {
        return vec3(0.0);  // facing away: its own shadow
    }
    float spec = pow(max(dot(normalize(l + normalize(to_eye)), n), 0.0), shininess);
    float lit = 1.0;
#ifdef SUN_SHADOWS
    lit = sun_shadow(world_pos, face_normal, l.z);
#endif
    return (albedo * lambert + vec3(spec * specular)) * u_sun_colour * lit;
}
#endif
