// Khronos PBR Neutral tone mapping (Khronos, 2024): base colours under light up to about
// 0.8 come out as they went in, only brighter light is compressed towards white, and hues
// are kept. ACES would darken and shift every colour, which a glTF author's base colour
// (checked in viewers that show it as authored) does not expect.
vec3 pbr_neutral(vec3 colour) {
    const float START = 0.8 - 0.04;
    const float DESATURATION = 0.15;
    float x = min(colour.r, min(colour.g, colour.b));
    float offset = x < 0.08 ? x - 6.25 * x * x : 0.04;
    colour -= offset;
    float peak = max(colour.r, max(colour.g, colour.b));
    if (peak < START) {
        return colour;
    }
    const float D = 1.0 - START;
    float new_peak = 1.0 - D * D / (peak + D - START);
    colour *= new_peak / peak;
    float g = 1.0 - 1.0 / (DESATURATION * (peak - new_peak) + 1.0);
    return mix(colour, vec3(new_peak), g);
}
