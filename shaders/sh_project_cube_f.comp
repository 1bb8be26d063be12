// Cube-map SH projection in float (devices without shaderFloat64): see sh_project_cube.glsl.
#version 460
#extension GL_GOOGLE_include_directive : require
#define SH_DOUBLE 0
#include "sh_project_cube.glsl"
