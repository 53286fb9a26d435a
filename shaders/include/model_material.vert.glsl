// What model files add to the lit vertex stage: with MODEL_UV1, a second UV set (glTF's
// TEXCOORD_1) with its own texture transform. Runs the shared surface stage first (its
// main renamed surface_main by the including file).
#ifdef MODEL_UV1
uniform mat4 u_texture_matrix1;
in vec2 in_texcoord1;
out vec2 v_texcoord1;
#endif

void main() {
    surface_main();
#ifdef MODEL_UV1
    v_texcoord1 = (u_texture_matrix1 * vec4(in_texcoord1, 0.0, 1.0)).xy;
#endif
}
