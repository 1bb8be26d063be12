// path_trace.glsl with the BVH traversal's double-precision re-evaluation of uncertain edge signs (shaderFloat64).
#version 460
#extension GL_GOOGLE_include_directive : require
#include "path_trace.glsl"
