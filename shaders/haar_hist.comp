// One radix pass of the search for the K-th largest selection key (src/passes/haar_light.h): the histogram of
// digit `pass` (8 bits, most significant first, over the 64-bit key (hi, lo)) of the keys whose earlier digits
// equal the prefix found so far. Integer atomics: the counts do not depend on the order the adds run in.
#version 460
#extension GL_GOOGLE_include_directive : require
#include "shared.h"

layout(local_size_x = HAAR_GPU_LOCAL) in;
layout(std430, set = 0, binding = HAAR_BIND_KEYS) readonly buffer key_buffer { uvec2 keys[]; };
layout(std430, set = 0, binding = HAAR_BIND_HIST) buffer hist_buffer { uint hist[]; };
layout(std430, set = 0, binding = HAAR_BIND_STATE) readonly buffer state_buffer { haar_select_state state; };
layout(push_constant) uniform push_block { haar_params params; };

shared uint local_hist[256];

// True when the digits before `pass` of (hi, lo) are those of the prefix.
bool matches(uvec2 key, uint pass)
{
    if (pass == 0u) return true;
    if (pass <= 4u) return (key.x >> (32u - 8u * pass)) == (state.prefix_hi >> (32u - 8u * pass));
    return key.x == state.prefix_hi && (key.y >> (64u - 8u * pass)) == (state.prefix_lo >> (64u - 8u * pass));
}

uint digit(uvec2 key, uint pass) { return pass < 4u ? (key.x >> (24u - 8u * pass)) & 255u : (key.y >> (56u - 8u * pass)) & 255u; }

void main()
{
    const uint lid = gl_LocalInvocationID.x, pass = params.pass;
    for (uint b = lid; b < 256u; b += HAAR_GPU_LOCAL) local_hist[b] = 0u;
    barrier();
    const uint first = gl_WorkGroupID.x * HAAR_GPU_HIST_ITEMS, last = min(first + HAAR_GPU_HIST_ITEMS, params.count);
    for (uint i = first + lid; i < last; i += HAAR_GPU_LOCAL) {
        const uvec2 key = keys[i];
        if (matches(key, pass)) atomicAdd(local_hist[digit(key, pass)], 1u);
    }
    barrier();
    for (uint b = lid; b < 256u; b += HAAR_GPU_LOCAL)
        if (local_hist[b] != 0u) atomicAdd(hist[pass * 256u + b], local_hist[b]);
}
