#version 460
#extension GL_GOOGLE_include_directive : require
// PRT bake, diffuse transport (src/passes/prt_bake.h): one workgroup per vertex, T_k = (1/S) sum_s R_k(w_s) over the
// S stratified cosine-weighted directions (prt_bake.glsl). Each invocation sums its own directions (s = lane,
// lane + 64, ...) in private memory; the 64 partial sums of each coefficient are then added in lane order, so the
// result does not depend on scheduling (bit-identical run to run).
#include "prt_bake.glsl"

layout(local_size_x = PRT_BAKE_LOCAL) in;
layout(std430, binding = PRT_BAKE_BIND_OUT) writeonly buffer Out { float out_t[]; };

shared float red[PRT_BAKE_LOCAL * PRT_BAKE_LOCAL];
float acc[ND];

void main()
{
    uint lane = gl_LocalInvocationID.x, local_v = gl_WorkGroupID.x, v = pc.first_vertex + local_v;
    for (uint e = 0u; e < ND; e++) acc[e] = 0.0;
    vec3 p = verts[v].position.xyz, n = verts[v].normal.xyz;
    vec3 org = rt_offset_ray(p, n);
    for (uint s = lane; s < pc.rays; s += PRT_BAKE_LOCAL) {
        vec3 w = prt_direction(v, s, n);
        if (prt_incident(v, org, w))
            for (uint e = 0u; e < ND; e++) acc[e] += g_r[e];
    }
    float inv = 1.0 / float(pc.rays);
    for (uint c0 = 0u; c0 < ND; c0 += PRT_BAKE_LOCAL) {
        for (uint j = 0u; j < PRT_BAKE_LOCAL; j++) red[lane * PRT_BAKE_LOCAL + j] = c0 + j < ND ? acc[c0 + j] : 0.0;
        barrier();
        if (c0 + lane < ND) {
            float sum = 0.0;
            for (uint d = 0u; d < PRT_BAKE_LOCAL; d++) sum += red[d * PRT_BAKE_LOCAL + lane];
            out_t[local_v * ND + c0 + lane] = sum * inv;
        }
        barrier();
    }
}
