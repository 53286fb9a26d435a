// What model files add to the lit fragment stage: which UV set each texture reads,
// emitted light (glTF's emissiveFactor x emissiveTexture x KHR_materials_emissive_strength,
// in the engine's colour space) and unlit materials (KHR_materials_unlit).
uniform vec3 u_emissive;          // black: nothing emitted (the default)
uniform sampler2D u_emissive_map;
uniform bool u_use_emissive_map;  // false: no texture fetch
uniform int u_diffuse_uv;         // 0: TEXCOORD_0, 1: TEXCOORD_1
uniform int u_bump_uv;
uniform int u_emissive_map_uv;
uniform bool u_unlit;             // true: the base colour as it is, no lights

in vec2 v_texcoord1;

vec2 model_uv(int set, vec2 first) {
    return set == 1 ? v_texcoord1 : first;
}

vec3 model_shade(vec3 albedo, vec3 lit, vec2 first) {
    vec3 emitted = u_emissive;
    if (u_use_emissive_map) {
        emitted *= texture(u_emissive_map, model_uv(u_emissive_map_uv, first)).rgb;
    }
    return (u_unlit ? albedo : lit) + emitted;
}
