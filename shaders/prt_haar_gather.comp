#version 460
#extension GL_GOOGLE_include_directive : require
// Interreflected Haar bake, one bounce over a chunk of W texels (src/passes/prt_haar_bounce_gpu.h; C twin:
// gather_thread in src/prt/prt_haar_bounce.c): invocation (texel t of the chunk, vertex v)
//     cur[v][c][t] = g_0[v][t] + sum_{e in G's row v} w_e,c prev[u_e][c][t]      per colour c,
// the entries in ascending order and zero weights skipped, summed in float with `precise` (no contraction into an
// fma), so each sum is formed as the twin forms it. Bounces are independent across texels, which is why the fields
// are cut into texel chunks (every vertex of a chunk in one binding).
#include "shared.h"

layout(local_size_x = PRT_HAAR_BAKE_LOCAL) in;
layout(push_constant) uniform Push { prt_haar_bake_push pc; };
layout(std430, binding = PRT_HAAR_GATHER_BIND_START) readonly buffer Start { uint start[]; };
layout(std430, binding = PRT_HAAR_GATHER_BIND_U) readonly buffer U { uint gu[]; };
layout(std430, binding = PRT_HAAR_GATHER_BIND_W) readonly buffer W { float gw[]; };
layout(std430, binding = PRT_HAAR_GATHER_BIND_G0) readonly buffer G0 { float g0[]; };
layout(std430, binding = PRT_HAAR_GATHER_BIND_PREV) readonly buffer Prev { float prev[]; };
layout(std430, binding = PRT_HAAR_GATHER_BIND_CUR) writeonly buffer Cur { float cur[]; };

void main()
{
    uint t = gl_GlobalInvocationID.x, v = pc.first_vertex + gl_WorkGroupID.y, n = pc.texels;
    if (t >= n) return;
    precise float r = g0[v * n + t], g = r, b = r;
    for (uint e = start[v]; e < start[v + 1u]; e++) {
        uint at = gu[e] * 3u * n + t;
        float wr = gw[3u * e], wg = gw[3u * e + 1u], wb = gw[3u * e + 2u];
        if (wr != 0.0) r += wr * prev[at];
        if (wg != 0.0) g += wg * prev[at + n];
        if (wb != 0.0) b += wb * prev[at + 2u * n];
    }
    uint o = v * 3u * n + t;
    cur[o] = r;
    cur[o + n] = g;
    cur[o + 2u * n] = b;
}
