#version 460
#extension GL_GOOGLE_include_directive : require
// The roofline's memory probe (bench/roofline_probe.c, docs/benchmarks.md "Roofline"): a straight copy of one
// large buffer into another, no arithmetic. Bytes = read + written = 8 per float. A grid-stride loop: a fixed,
// modest number of invocations (shared.h ROOFLINE_COPY_INVOCATIONS, fewer on CPU devices) walks the whole range,
// four independent loads in flight per invocation, consecutive invocations on consecutive floats (every cache line
// and SIMD load used whole; on lavapipe floats copy faster than vec4s: 0.64 against 0.40 GB/s on the loaded
// machine). Few workgroups matter on CPU devices, where each workgroup has a fixed start-up cost (tens of
// microseconds on lavapipe) that one element per invocation would measure instead of the memory. The host binds
// both buffers in ranges of at most 2^27 bytes (the smallest maxStorageBufferRange Vulkan allows) whose float count
// is a multiple of 4 x the invocations.
#include "shared.h"

layout(local_size_x = ROOFLINE_LOCAL) in;
layout(std430, binding = 0) readonly buffer src_buffer { float src[]; };
layout(std430, binding = 1) writeonly buffer dst_buffer { float dst[]; };
layout(push_constant) uniform push_block { roofline_copy_params params; };

void main()
{
    // The trip count is the same for every invocation (uniform control flow: no per-lane masks on CPU devices).
    const uint stride = gl_NumWorkGroups.x * ROOFLINE_LOCAL, trips = 4u * params.elements / (4u * stride);
    for (uint k = 0u; k < trips; k++) {
        const uint i = gl_GlobalInvocationID.x + 4u * stride * k;
        const float a = src[i], b = src[i + stride], c = src[i + 2u * stride], d = src[i + 3u * stride];
        dst[i] = a;
        dst[i + stride] = b;
        dst[i + 2u * stride] = c;
        dst[i + 3u * stride] = d;
    }
}
