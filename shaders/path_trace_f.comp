// path_trace.glsl for devices without shaderFloat64 (RT_NO_FP64, see rt_ray.glsl).
#version 460
#extension GL_GOOGLE_include_directive : require
#define RT_NO_FP64
#include "path_trace.glsl"
