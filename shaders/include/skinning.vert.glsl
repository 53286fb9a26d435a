// Skinning (glTF skins): each vertex moved by up to four joints of its part's palette.
// The palette is a row of RGBA32F texels, three a joint (the top rows of its matrix),
// rewritten every frame by engine/skinning.py; weights sum to one.
uniform sampler2D u_joints;
in vec4 in_joints;
in vec4 in_weights;

mat4 joint_matrix(float joint) {
    int x = int(joint + 0.5) * 3;
    vec4 r0 = texelFetch(u_joints, ivec2(x, 0), 0);
    vec4 r1 = texelFetch(u_joints, ivec2(x + 1, 0), 0);
    vec4 r2 = texelFetch(u_joints, ivec2(x + 2, 0), 0);
    return transpose(mat4(r0, r1, r2, vec4(0.0, 0.0, 0.0, 1.0)));
}

// The instance's model matrix times the vertex's blended joint matrix: normals and
// tangents follow through the surface stage's cofactor normal matrix of this product.
mat4 skinned_model() {
    mat4 skin = in_weights.x * joint_matrix(in_joints.x)
              + in_weights.y * joint_matrix(in_joints.y)
              + in_weights.z * joint_matrix(in_joints.z)
              + in_weights.w * joint_matrix(in_joints.w);
    return instance_model() * skin;
}
