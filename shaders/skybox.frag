#version 330 core
uniform samplerCube u_cube;

in vec3 v_direction;
out vec4 f_colour;

void main() {
    f_colour = vec4(texture(u_cube, normalize(v_direction)).rgb, 1.0);
}
