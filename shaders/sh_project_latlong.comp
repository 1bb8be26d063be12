// Lat-long SH projection in double (devices with shaderFloat64): see sh_project_latlong.glsl.
#version 460
#extension GL_GOOGLE_include_directive : require
#define SH_DOUBLE 1
#include "sh_project_latlong.glsl"
