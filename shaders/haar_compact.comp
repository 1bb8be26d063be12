// The selection's outputs (src/passes/haar_light.h): a coefficient is kept when its key is >= the K-th largest
// key (haar_pick.comp's final prefix; keys are unique, so exactly K are). Three modes, one dispatch each:
//   HAAR_COMPACT_LIGHT  the dense lighting vector (the coefficient's RGB and w = 1 where kept, else 0: the next
//                       selection's hysteresis reads w) and each group's kept count
//   HAAR_COMPACT_SCAN   one workgroup: the groups' exclusive offsets in group order, K into the kept header
//   HAAR_COMPACT_WRITE  every group writes its kept (index, value) terms, by index ascending, from its offset
// No atomics: the list is the same run to run.
#version 460
#extension GL_GOOGLE_include_directive : require
#include "shared.h"

layout(local_size_x = HAAR_GPU_LOCAL) in;
layout(std430, set = 0, binding = HAAR_BIND_COEFFS) readonly buffer coeff_buffer { vec4 coeffs[]; };
layout(std430, set = 0, binding = HAAR_BIND_KEYS) readonly buffer key_buffer { uvec2 keys[]; };
layout(std430, set = 0, binding = HAAR_BIND_STATE) readonly buffer state_buffer { haar_select_state state; };
layout(std430, set = 0, binding = HAAR_BIND_GROUPS) buffer group_buffer { uint groups[]; };
layout(std430, set = 0, binding = HAAR_BIND_LIGHT) writeonly buffer light_buffer { vec4 light[]; };
layout(std430, set = 0, binding = HAAR_BIND_KEPT) writeonly buffer kept_buffer { haar_kept kept_head; haar_term kept[]; };
layout(push_constant) uniform push_block { haar_params params; };

shared uint flags[HAAR_GPU_COMPACT_ITEMS];
shared uint offsets[HAAR_GPU_COMPACT_ITEMS];

bool is_kept(uint i)
{
    const uvec2 key = keys[i];
    return key.x > state.prefix_hi || (key.x == state.prefix_hi && key.y >= state.prefix_lo);
}

void main()
{
    const uint lid = gl_LocalInvocationID.x, mode = params.pass, first = gl_WorkGroupID.x * HAAR_GPU_COMPACT_ITEMS;
    if (mode == HAAR_COMPACT_SCAN) {
        if (gl_WorkGroupID.x != 0u || lid != 0u) return;
        uint acc = 0u;
        for (uint g = 0u; g < params.groups; g++) {
            groups[params.groups + g] = acc;
            acc += groups[g];
        }
        kept_head = haar_kept(acc, 0u, 0u, 0u);
        return;
    }
    for (uint q = lid; q < HAAR_GPU_COMPACT_ITEMS; q += HAAR_GPU_LOCAL) {
        const uint i = first + q;
        const bool k = i < params.count && is_kept(i);
        flags[q] = k ? 1u : 0u;
        if (mode == HAAR_COMPACT_LIGHT && i < params.count) light[i] = k ? vec4(coeffs[i].rgb, 1.0) : vec4(0.0);
    }
    barrier();
    if (lid == 0u) { // a serial scan of 256 flags: cheap next to the passes over all coefficients
        uint acc = 0u;
        for (uint q = 0u; q < HAAR_GPU_COMPACT_ITEMS; q++) {
            offsets[q] = acc;
            acc += flags[q];
        }
        if (mode == HAAR_COMPACT_LIGHT) groups[gl_WorkGroupID.x] = acc;
    }
    barrier();
    if (mode != HAAR_COMPACT_WRITE) return;
    const uint base = groups[params.groups + gl_WorkGroupID.x];
    for (uint q = lid; q < HAAR_GPU_COMPACT_ITEMS; q += HAAR_GPU_LOCAL)
        if (flags[q] != 0u) {
            const vec3 c = coeffs[first + q].rgb;
            kept[base + offsets[q]] = haar_term(first + q, c.r, c.g, c.b);
        }
}
