#version 330 core
// Skinned model parts: lit.vert with the instance matrix replaced by the skinned one.
// Drawn as program skinned@lit (this vertex stage, lit.frag); every include is read once,
// so surface_instanced's own include of instance.vert.glsl adds nothing here.
#include "include/instance.vert.glsl"
#include "include/skinning.vert.glsl"
#define instance_model skinned_model
#define main surface_main
#include "include/surface_instanced.vert.glsl"
#undef main
#undef instance_model
#include "include/model_material.vert.glsl"
