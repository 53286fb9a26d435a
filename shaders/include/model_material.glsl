// What model files add to the lit fragment stage, each only in the program variant that
// asks for it (lit#MODEL_UV1,..., engine.model_system): a CPU renderer runs both sides
// of a uniform branch, so switched-off code must not be there at all.
//   MODEL_UV1          textures may read the second UV set (glTF's TEXCOORD_1)
//   MODEL_EMISSIVE     emitted light: emissiveFactor x KHR_materials_emissive_strength
//   MODEL_EMISSIVE_MAP ... times the emissive texture
//   MODEL_UNLIT        the base colour as it is, no lights (KHR_materials_unlit)
uniform int u_diffuse_uv;  // 0: TEXCOORD_0, 1: TEXCOORD_1
uniform int u_bump_uv;

#ifdef MODEL_UV1
in vec2 v_texcoord1;
#endif
#ifdef MODEL_EMISSIVE
uniform vec3 u_emissive;  // in the engine's colour space
#endif
#ifdef MODEL_EMISSIVE_MAP
uniform sampler2D u_emissive_map;
uniform int u_emissive_map_uv;
#endif

vec2 model_uv(int set, vec2 first) {
#ifdef MODEL_UV1
    return set == 1 ? v_texcoord1 : first;
#else
    return first;
#endif
}

vec3 model_shade(vec3 albedo, vec3 lit, vec2 first) {
    vec3 shaded = lit;
#ifdef MODEL_UNLIT
    shaded = albedo;
#endif
#ifdef MODEL_EMISSIVE
    vec3 emitted = u_emissive;
#ifdef MODEL_EMISSIVE_MAP
    emitted *= texture(u_emissive_map, model_uv(u_emissive_map_uv, first)).rgb;
#endif
    shaded += emitted;
#endif
    return shaded;
}
