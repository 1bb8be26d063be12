// Shared declarations of the SH projection shaders (docs/sh.md "GPU projection"). The including .comp defines
// SH_DOUBLE 1 (double path, needs shaderFloat64) or 0 (float path) first. REAL is the precision of everything the
// projection computes: tables, basis, sums. Texels are read as float (they are RGBA32F) and converted exactly.
#ifndef SH_PROJECT_COMMON_GLSL
#define SH_PROJECT_COMMON_GLSL
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "shared.h"

#if SH_DOUBLE
#define REAL double
#define RVEC3 dvec3
#else
#define REAL float
#define RVEC3 vec3
#endif

layout(constant_id = 0) const int ORDER = 3; // bands L (1 .. 10): L^2 coefficients
const int NCOEF = ORDER * ORDER;

layout(std430, set = 0, binding = SH_GPU_BIND_CONSTS) readonly buffer consts_buffer { REAL kc[]; };
layout(push_constant) uniform push_block { sh_gpu_params params; };

REAL sh_a(int l, int m) { return kc[SH_GPU_CONST_A + 10 * l + m]; }
REAL sh_b(int l, int m) { return kc[SH_GPU_CONST_B + 10 * l + m]; }
REAL sh_nmm(int m) { return kc[SH_GPU_CONST_NMM + m]; }

// Partial sums of one workgroup: each of the SH_GPU_LANES invocations stores its own sums, then invocation t adds
// entries t, t + LANES, ... over the invocations in index order (fixed order: bit-identical run to run) and writes
// them to partials[group]. Every invocation must call this (it contains a barrier).
// The sums live in shared memory from the start (sh_acc_add): 3 L^2 of them per invocation would not fit in
// registers, and as variables they make lavapipe's JIT take seconds.
shared REAL sh_red[SH_GPU_LANES * NCOEF * 3];
void sh_acc_add(uint base, int k, RVEC3 v)
{
    const uint o = base + 3u * uint(k);
    sh_red[o] += v.x;
    sh_red[o + 1u] += v.y;
    sh_red[o + 2u] += v.z;
}
#endif
