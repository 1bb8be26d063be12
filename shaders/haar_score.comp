// Selection keys of the lighting's coefficients (src/passes/haar_light.h; C twin: basis_select in
// src/basis/basis.c). With m = |c_i| over RGB, the score is 0 (linear), m (magnitude), m * support solid angle
// (area) or m * transport weight (transport), computed in float. The key is the 64-bit pair (hi, lo) = (the
// score's bits, ~rank), rank = the position of i in the coarse-to-fine order: a non-negative float's bits order as
// the float does, so the K largest keys are the K highest scores with ties to the coarser term, as basis_select
// breaks them; the always-kept terms (the six face averages, ranks 0..5) get hi = ~0 and come first. With
// params.hysteresis = h > 0 the score of a term the previous selection kept (its dense lighting entry's w = 1, which
// haar_compact writes) is multiplied by 1 + h (in float), so it is replaced only when clearly beaten.
#version 460
#extension GL_GOOGLE_include_directive : require
#include "shared.h"

layout(local_size_x = HAAR_GPU_LOCAL) in;
layout(std430, set = 0, binding = HAAR_BIND_COEFFS) readonly buffer coeff_buffer { vec4 coeffs[]; };
layout(std430, set = 0, binding = HAAR_BIND_RANK) readonly buffer rank_buffer { uint rank[]; };
layout(std430, set = 0, binding = HAAR_BIND_SUPPORT) readonly buffer support_buffer { float support[]; };
layout(std430, set = 0, binding = HAAR_BIND_WEIGHTS) readonly buffer weight_buffer { float weight[]; };
layout(std430, set = 0, binding = HAAR_BIND_KEYS) writeonly buffer key_buffer { uvec2 keys[]; };
layout(std430, set = 0, binding = HAAR_BIND_LIGHT) readonly buffer light_buffer { vec4 prev_light[]; };
layout(push_constant) uniform push_block { haar_params params; };

void main()
{
    const uint i = gl_GlobalInvocationID.x;
    if (i >= params.count) return;
    const vec3 c = coeffs[i].rgb;
    const float m = sqrt(c.r * c.r + c.g * c.g + c.b * c.b);
    float score = 0.0;
    if (params.rule == HAAR_RULE_MAGNITUDE) score = m;
    else if (params.rule == HAAR_RULE_AREA) score = m * support[i];
    else if (params.rule == HAAR_RULE_TRANSPORT) score = m * weight[i];
    if (params.hysteresis > 0.0 && prev_light[i].w != 0.0) score *= 1.0 + params.hysteresis;
    const uint rk = rank[i];
    keys[i] = uvec2(rk < params.always_kept ? 0xffffffffu : floatBitsToUint(score), ~rk);
}
