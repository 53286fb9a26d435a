#version 330 core
#include "include/surface.vert.glsl"
