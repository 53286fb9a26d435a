#version 330 core
// The shared instanced surface stage, renamed so the model-material stage can wrap it.
#define main surface_main
#include "include/surface_instanced.vert.glsl"
#undef main
#include "include/model_material.vert.glsl"
