#version 330 core
// glTF's metallic-roughness materials (the specification's appendix B) in linear light:
// the point lights and the sun (with its shadows) through Cook-Torrance GGX, the sky or
// a reflection probe through image-based light (a diffuse irradiance cube, a prefiltered
// specular mip chain and the split-sum BRDF table, engine/render/ibl.py), with the
// single-scattering energy lost at high roughness put back (Fdez-Agueera 2019) so a white
// furnace stays white. Colour maps and colours are decoded from sRGB, data maps are read
// as they are; the result is tone mapped (include/tone_map.glsl) and encoded to sRGB.
//   PBR_METAL_ROUGH_MAP  metallic (b) and roughness (g) from a texture
//   PBR_OCCLUSION_MAP    ambient occlusion (r) on the image-based light
//   PBR_LINEAR_OUTPUT    no tone mapping and no encoding (the furnace test reads light)
#include "include/lights.glsl"
#include "include/model_material.glsl"
#include "include/sun.glsl"
#include "include/pbr_brdf.glsl"
#include "include/tone_map.glsl"

uniform sampler2D u_diffuse;
uniform sampler2D u_bump;
uniform bool u_use_diffuse;
uniform bool u_use_bump;
uniform float u_alpha_cutoff;
uniform float u_metallic;
uniform float u_roughness;
uniform float u_normal_scale;
uniform vec3 u_emissive_linear;  // emissiveFactor x strength, unclipped
#ifdef PBR_METAL_ROUGH_MAP
uniform sampler2D u_metal_rough;
uniform int u_metal_rough_uv;
#endif
#ifdef PBR_OCCLUSION_MAP
uniform sampler2D u_occlusion;
uniform int u_occlusion_uv;
uniform float u_occlusion_strength;
#endif
uniform samplerCube u_irradiance;
uniform samplerCube u_prefiltered;
uniform sampler2D u_brdf_lut;
uniform float u_prefiltered_lods;  // the chain's last level: roughness 1
uniform float u_env_rotation;      // degrees about +Y, the sky's
uniform float u_env_intensity;
uniform float u_exposure;

in vec3 v_world_pos;
in vec3 v_normal;
in vec3 v_tangent;
in vec3 v_bitangent;
in vec2 v_texcoord;
in vec4 v_colour;
flat in float v_handedness;
out vec4 f_colour;

vec3 env_direction(vec3 d) {
    float a = radians(u_env_rotation);  // as the sky turns its ray (skybox.vert)
    return vec3(cos(a) * d.x + sin(a) * d.z, d.y, -sin(a) * d.x + cos(a) * d.z);
}

// One light's direct contribution (radiance already scaled by falloff and shadow).
vec3 direct(vec3 albedo, vec3 f0, float metallic, float alpha, vec3 n, vec3 v, vec3 l) {
    float n_dot_l = max(dot(n, l), 0.0);
    if (n_dot_l <= 0.0) {
        return vec3(0.0);
    }
    vec3 h = normalize(l + v);
    float n_dot_v = max(dot(n, v), 1e-4);
    vec3 f = f_schlick(f0, max(dot(v, h), 0.0));
    vec3 spec = f * d_ggx(max(dot(n, h), 0.0), alpha) * v_smith_ggx_correlated(n_dot_l, n_dot_v, alpha);
    vec3 diffuse = (1.0 - f) * (1.0 - metallic) * albedo / PI;
    return (diffuse + spec) * n_dot_l * PI;  // lights are given as the irradiance they bring
}

vec3 point_lights_pbr(vec3 albedo, vec3 f0, float metallic, float alpha, vec3 n, vec3 v) {
    vec3 total = vec3(0.0);
    for (int i = 0; i < u_light_count; ++i) {
        vec3 to_light = u_light_pos[i] - v_world_pos;
        float dist = length(to_light);
        if (dist >= u_light_radius[i]) {
            continue;
        }
        float atten = 1.0 - dist / u_light_radius[i];
        vec3 radiance = srgb_to_linear(u_light_colour[i].rgb) * atten;
        total += direct(albedo, f0, metallic, alpha, n, v, to_light / max(dist, 1e-4)) * radiance;
    }
    return total;
}

vec3 image_light(vec3 albedo, vec3 f0, float metallic, float roughness, vec3 n, vec3 v) {
    float n_dot_v = clamp(dot(n, v), 1e-4, 1.0);
    vec2 ab = texture(u_brdf_lut, vec2(n_dot_v, roughness)).rg;
    vec3 r = reflect(-v, n);
    vec3 radiance = textureLod(u_prefiltered, env_direction(r), roughness * u_prefiltered_lods).rgb;
    vec3 irradiance = texture(u_irradiance, env_direction(n)).rgb;
    // Fresnel with roughness (Fdez-Agueera's k_S), then the multiple-scattering share.
    vec3 fr = max(vec3(1.0 - roughness), f0) - f0;
    vec3 ks = f0 + fr * pow(1.0 - n_dot_v, 5.0);
    vec3 fss_ess = ks * ab.x + ab.y;
    float ess = ab.x + ab.y;
    float ems = 1.0 - ess;
    vec3 f_avg = f0 + (1.0 - f0) / 21.0;
    vec3 fms_ems = ems * fss_ess * f_avg / (1.0 - ems * f_avg);
    vec3 kd = albedo * (1.0 - metallic) * (1.0 - fss_ess - fms_ems);
    return (fss_ess * radiance + (fms_ems + kd) * irradiance) * u_env_intensity;
}

void main() {
    vec4 base = vec4(srgb_to_linear(v_colour.rgb), v_colour.a);
    if (u_use_diffuse) {
        vec4 texel = texture(u_diffuse, model_uv(u_diffuse_uv, v_texcoord));
        base *= vec4(srgb_to_linear(texel.rgb), texel.a);
    }
    if (base.a < u_alpha_cutoff) {
        discard;
    }
    float metallic = u_metallic;
    float roughness = u_roughness;
#ifdef PBR_METAL_ROUGH_MAP
    vec4 mr = texture(u_metal_rough, model_uv(u_metal_rough_uv, v_texcoord));
    metallic *= mr.b;
    roughness *= mr.g;
#endif
    metallic = clamp(metallic, 0.0, 1.0);
    roughness = clamp(roughness, 0.03, 1.0);
    float alpha = roughness * roughness;
    vec3 n = normalize(v_normal);
    if (u_use_bump) {
        vec3 t = texture(u_bump, model_uv(u_bump_uv, v_texcoord)).rgb * 2.0 - 1.0;
        t.xy *= u_normal_scale;
        n = normalize(mat3(normalize(v_tangent), normalize(v_bitangent), n) * t);
    }
    bool back = gl_FrontFacing != (v_handedness > 0.0);
    if (back) {
        n = -n;  // a double-sided surface seen from behind is lit on that side
    }
    vec3 v = normalize(u_camera_pos - v_world_pos);
    vec3 f0 = mix(vec3(0.04), base.rgb, metallic);
    vec3 albedo = base.rgb;
    vec3 ambient = image_light(albedo, f0, metallic, roughness, n, v);
#ifdef PBR_OCCLUSION_MAP
    float ao = texture(u_occlusion, model_uv(u_occlusion_uv, v_texcoord)).r;
    ambient *= 1.0 + u_occlusion_strength * (ao - 1.0);
#endif
    vec3 light = ambient + point_lights_pbr(albedo, f0, metallic, alpha, n, v);
#ifdef SUN
    vec3 face_n = normalize(back ? -v_normal : v_normal);
    float cos_l = dot(face_n, u_sun_direction);
    if (cos_l > 0.0) {
        float lit = 1.0;
#ifdef SUN_SHADOWS
        lit = sun_shadow(v_world_pos, face_n, cos_l);
#endif
        vec3 sun = srgb_to_linear(u_sun_colour) * lit;
        light += direct(albedo, f0, metallic, alpha, n, v, u_sun_direction) * sun;
    }
#endif
    vec3 emitted = u_emissive_linear;
#ifdef MODEL_EMISSIVE_MAP
    emitted *= srgb_to_linear(texture(u_emissive_map, model_uv(u_emissive_map_uv, v_texcoord)).rgb);
#endif
#ifdef MODEL_UNLIT
    light = albedo;
#endif
    vec3 colour = (light + emitted) * u_exposure;
#ifdef PBR_LINEAR_OUTPUT
    f_colour = vec4(colour, base.a);
#else
    f_colour = vec4(linear_to_srgb(pbr_neutral(colour)), base.a);
#endif
}
