// What model files add to the lit vertex stage: a second UV set (glTF's TEXCOORD_1),
// with its own texture transform. A mesh without one reads (0, 0): the attribute is
// simply not bound. Runs the shared surface stage first (its main renamed surface_main).
uniform mat4 u_texture_matrix1;
in vec2 in_texcoord1;
out vec2 v_texcoord1;

void main() {
    surface_main();
    v_texcoord1 = (u_texture_matrix1 * vec4(in_texcoord1, 0.0, 1.0)).xy;
}
