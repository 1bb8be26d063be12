// After a radix pass (haar_hist.comp): the digit of the K-th largest key, found by walking the pass's histogram
// from the top bin down until the count reaches `need`; the keys of the higher bins are taken, so need drops by
// their count. One invocation: 256 bins.
#version 460
#extension GL_GOOGLE_include_directive : require
#include "shared.h"

layout(local_size_x = 1) in;
layout(std430, set = 0, binding = HAAR_BIND_HIST) readonly buffer hist_buffer { uint hist[]; };
layout(std430, set = 0, binding = HAAR_BIND_STATE) buffer state_buffer { haar_select_state state; };
layout(push_constant) uniform push_block { haar_params params; };

void main()
{
    const uint pass = params.pass, need = state.need;
    uint acc = 0u, d = 0u;
    for (int b = 255; b >= 0; b--) {
        const uint h = hist[pass * 256u + uint(b)];
        if (acc + h >= need) {
            d = uint(b);
            break;
        }
        acc += h;
    }
    state.need = need - acc;
    if (pass < 4u) state.prefix_hi |= d << (24u - 8u * pass);
    else state.prefix_lo |= d << (56u - 8u * pass);
}
