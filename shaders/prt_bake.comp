#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_arithmetic : require
// PRT bake, diffuse transport (src/passes/prt_bake.h): one workgroup per vertex, T_k = (1/S) sum_s R_k(w_s) over the
// S stratified cosine-weighted directions (prt_bake.glsl). The workgroup is one subgroup (local size = the device's
// subgroup size, specialization constant 3: 8 on lavapipe, one SIMD vector); invocation i takes directions i, i + n,
// ..., so the lanes of a vector trace neighbouring strata together (coherent rays), and each keeps its sums in
// registers (constant indices only: prt_sh.glsl). The lanes' sums are added by subgroupAdd, then the subgroups' in
// subgroup order: the result does not depend on scheduling (bit-identical run to run on a device).
#include "prt_bake.glsl"

layout(local_size_x_id = 3) in;
layout(std430, binding = PRT_BAKE_BIND_OUT) writeonly buffer Out { float out_t[]; };

const uint SUMS = TRACE == PRT_BAKE_TRACE_GATHER ? ND : NK; // the direct pass sums one channel and writes it to all
shared float red[PRT_BAKE_MAX_SUBGROUPS * 300];
shared uint vis[PRT_MAX_RAYS / 32u + 128u]; // visibility bits of the direct pass (lane-major, whole words per lane)
float acc[300];

#define ZERO(e) acc[e] = 0.0;
#define ADD_Y1(k) if ((k) < NK) acc[k] += prt_y[k];
#define ADD_Y3(k)                                                                                                 \
    if ((k) < NK) {                                                                                               \
        acc[3 * (k)] += prt_y[k];                                                                                 \
        acc[3 * (k) + 1] += prt_y[k];                                                                             \
        acc[3 * (k) + 2] += prt_y[k];                                                                             \
    }
#define ADD_R(e) if ((e) < ND) acc[e] += prt_r[e];
#define REDUCE(e)                                                                                                 \
    if ((e) < SUMS) {                                                                                             \
        float t = subgroupAdd(acc[e]);                                                                            \
        if (subgroupElect()) red[gl_SubgroupID * 300u + (e)] = t;                                                 \
    }

void main()
{
    uint local_v = gl_WorkGroupID.x, v = pc.first_vertex + local_v;
    PRT_FOR_E(ZERO)
    vec3 p = verts[v].position.xyz, n = verts[v].normal.xyz;
    vec3 org = rt_offset_ray(p, n);
    uint lane = gl_LocalInvocationID.x, step = gl_WorkGroupSize.x;
    if (TRACE == PRT_BAKE_TRACE_GATHER) {
        for (uint s = lane; s < pc.rays; s += step) {
            uint got = prt_incident(org, prt_direction(v, s, n));
            if (got == PRT_RAY_ESCAPED) {
                if (CHANNELS == 3u) {
                    PRT_FOR_K(ADD_Y3)
                } else {
                    PRT_FOR_K(ADD_Y1)
                }
            } else if (got == PRT_RAY_GATHERED) {
                PRT_FOR_E(ADD_R)
            }
        }
    } else {
        // Visibility of every direction first, one bit each in shared memory (each lane owns whole words), then the
        // basis for the visible ones: the sums are not live across the traversal, which would push them out of
        // registers at every node.
        uint per_lane = (pc.rays + step - 1u) / step, words = (per_lane + 31u) / 32u;
        for (uint wi = 0u; wi < words; wi++) {
            uint bits = 0u;
            for (uint j = 0u; j < 32u; j++) {
                uint s = lane + (wi * 32u + j) * step;
                if (s < pc.rays && (TRACE == PRT_BAKE_TRACE_NONE || !rt_any_hit(org, prt_direction(v, s, n), 0.0, 1.0 / 0.0)))
                    bits |= 1u << j;
            }
            vis[lane * words + wi] = bits;
        }
        for (uint wi = 0u; wi < words; wi++) {
            uint bits = vis[lane * words + wi];
            for (uint j = 0u; j < 32u; j++) {
                if ((bits & (1u << j)) == 0u) continue;
                prt_sh_eval(prt_direction(v, lane + (wi * 32u + j) * step, n));
                PRT_FOR_K(ADD_Y1)
            }
        }
    }
    PRT_FOR_E(REDUCE)
    barrier();
    float inv = 1.0 / float(pc.rays);
    for (uint e = gl_LocalInvocationID.x; e < SUMS; e += gl_WorkGroupSize.x) {
        float sum = 0.0;
        for (uint g = 0u; g < gl_NumSubgroups; g++) sum += red[g * 300u + e];
        if (SUMS == ND) {
            out_t[local_v * ND + e] = sum * inv;
        } else {
            for (uint c = 0u; c < CHANNELS; c++) out_t[local_v * ND + e * CHANNELS + c] = sum * inv;
        }
    }
}
