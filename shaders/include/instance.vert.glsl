// Per-instance data as instanced vertex attributes (divisor 1): the top three rows of
// the model matrix and a colour, 64 bytes an instance, from the pass's instance buffer
// (engine/render/instancing.py). The bottom row of an affine matrix is always 0 0 0 1.
#ifdef STATIC
// A static batch (engine/render/static_batches.py): vertices already in world space,
// the instance colour in the vertex colour. The compiler folds the model maths away.
const vec4 in_instance_colour = vec4(1.0);

mat4 instance_model() {
    return mat4(1.0);
}
#else
in vec4 in_instance_r0;
in vec4 in_instance_r1;
in vec4 in_instance_r2;
in vec4 in_instance_colour;

mat4 instance_model() {
    return transpose(mat4(in_instance_r0, in_instance_r1, in_instance_r2,
                          vec4(0.0, 0.0, 0.0, 1.0)));
}
#endif

// The inverse transpose up to a positive factor: the cofactor matrix, with the sign of
// the determinant taken out so a mirrored model keeps its normals pointing outwards.
// Normals are normalised afterwards, so the factor never shows; no inverse is needed.
mat3 cofactor_normal_matrix(mat3 m, out float handedness) {
    mat3 c = mat3(cross(m[1], m[2]), cross(m[2], m[0]), cross(m[0], m[1]));
    handedness = dot(m[0], c[0]) < 0.0 ? -1.0 : 1.0;
    return c * handedness;
}
