// rt_trace.glsl with the double-precision re-evaluation of uncertain edge signs (needs shaderFloat64).
#version 460
#extension GL_GOOGLE_include_directive : require
#include "rt_trace.glsl"
