#version 330 core
// The lit pass's vertex stage, as is: a model part drawn by pbr reads the same vertices.
#ifdef MODEL_UV1
// The shared instanced surface stage, renamed so the model-material stage can wrap it.
#define main surface_main
#endif
#include "include/surface_instanced.vert.glsl"
#ifdef MODEL_UV1
#undef main
#include "include/model_material.vert.glsl"
#endif
