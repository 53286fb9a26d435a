#version 330 core
// One triangle over the bake target (a cube face, or the BRDF table).
#include "include/fullscreen.vert.glsl"
