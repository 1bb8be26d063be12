#version 460
#extension GL_GOOGLE_include_directive : require
// The roofline's compute probe (bench/roofline_probe.c, docs/benchmarks.md "Roofline"): ROOFLINE_FMA_CHAINS
// independent chains of vec4 fma per invocation, `iterations` steps each, so that neither the latency of one fma
// (the chains are independent) nor the issue width (vec4: four lanes per instruction, and the invocations side by
// side in SIMD lanes on CPU devices) limits the rate: FLOP = invocations x iterations x chains x 4 lanes x 2.
// x <- x m + c with m = 1 - 2^-10 and c = 2^-10 (push constants, unknown to the compiler) converges to 1 from any
// start in [0, 2]: no overflow, no denormal, and nothing the compiler can fold away. The result is stored, so the
// chains are live.
#include "shared.h"

layout(local_size_x = ROOFLINE_LOCAL) in;
layout(std430, binding = 0) writeonly buffer out_buffer { vec4 result[]; };
layout(push_constant) uniform push_block { roofline_fma_params params; };

void main()
{
    const uint i = gl_GlobalInvocationID.x;
    const vec4 m = vec4(params.m), c = vec4(params.c);
    const float s = float(i & 1023u) * (1.0 / 1024.0);
    vec4 x0 = vec4(s, s + 0.1, s + 0.2, s + 0.3), x1 = x0 + 0.01, x2 = x0 + 0.02, x3 = x0 + 0.03;
    vec4 x4 = x0 + 0.04, x5 = x0 + 0.05, x6 = x0 + 0.06, x7 = x0 + 0.07;
    for (uint k = 0u; k < params.iterations; k++) {
        x0 = fma(x0, m, c), x1 = fma(x1, m, c), x2 = fma(x2, m, c), x3 = fma(x3, m, c);
        x4 = fma(x4, m, c), x5 = fma(x5, m, c), x6 = fma(x6, m, c), x7 = fma(x7, m, c);
    }
    result[i] = ((x0 + x1) + (x2 + x3)) + ((x4 + x5) + (x6 + x7));
}
