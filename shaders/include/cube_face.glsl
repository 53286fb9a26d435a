// The direction through texel (s, t) of cube face u_face, by the specification's table
// (OpenGL 4.6, table 8.19): the bakes draw a face at a time into a square target.
uniform int u_face;  // 0..5: +X, -X, +Y, -Y, +Z, -Z

vec3 cube_face_direction(vec2 uv) {
    vec2 st = uv * 2.0 - 1.0;
    if (u_face == 0) return normalize(vec3(1.0, -st.y, -st.x));
    if (u_face == 1) return normalize(vec3(-1.0, -st.y, st.x));
    if (u_face == 2) return normalize(vec3(st.x, 1.0, st.y));
    if (u_face == 3) return normalize(vec3(st.x, -1.0, -st.y));
    if (u_face == 4) return normalize(vec3(st.x, -st.y, 1.0));
    return normalize(vec3(-st.x, -st.y, -1.0));
}
