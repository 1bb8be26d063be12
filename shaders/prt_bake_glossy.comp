#version 460
#extension GL_GOOGLE_include_directive : require
// PRT bake, glossy transport (src/passes/prt_bake.h): the diffuse vector T_i = (1/S) sum R_i and the matrix
// M_ji = (pi/S) sum_s R_i(w_s) phi_l(j) Y_j(r(w_s)), r(w) = 2 (n.w) n - w, of one vertex per workgroup. Directions
// are taken 64 at a time: each lane writes its R and P_j = phi_l Y_j(r) to shared memory, then every lane adds
// the batch into the matrix entries it owns (entry e = lane + 64 q), directions in order: deterministic.
#include "prt_bake.glsl"

layout(local_size_x = PRT_BAKE_LOCAL) in;
layout(std430, binding = PRT_BAKE_BIND_OUT) writeonly buffer Out { float out_t[]; };
layout(std430, binding = PRT_BAKE_BIND_OUT_GLOSSY) writeonly buffer OutG { float out_m[]; };

const uint NM = ND * NK;                 // matrix entries [j][i][c]
const uint NE = NM + ND;                 // + the diffuse vector
const uint PER_LANE = (NE + PRT_BAKE_LOCAL - 1u) / PRT_BAKE_LOCAL;
shared float s_r[PRT_BAKE_LOCAL * ND];
shared float s_p[PRT_BAKE_LOCAL * NK];
float acc[PER_LANE];

void main()
{
    uint lane = gl_LocalInvocationID.x, local_v = gl_WorkGroupID.x, v = pc.first_vertex + local_v;
    for (uint q = 0u; q < PER_LANE; q++) acc[q] = 0.0;
    vec3 p = verts[v].position.xyz, n = verts[v].normal.xyz;
    vec3 org = rt_offset_ray(p, n);
    // phi_l of the vertex's lobe (brdf.h brdf_phong_zh, in float).
    float e = verts[v].albedo_exponent.w;
    float phi[ORDER];
    float i2 = 0.0, i1 = 0.0;
    for (uint l = 0u; l < ORDER; l++) {
        float il = l == 0u ? 1.0 / (e + 1.0) : l == 1u ? 1.0 / (e + 2.0) : i2 * (e - float(l) + 2.0) / (e + float(l) + 1.0);
        phi[l] = (e + 2.0) * il;
        i2 = i1;
        i1 = il;
    }
    for (uint base = 0u; base < pc.rays; base += PRT_BAKE_LOCAL) {
        uint s = base + lane;
        bool live = false;
        if (s < pc.rays) {
            vec3 w = prt_direction(v, s, n);
            uint got = prt_incident(org, w);
            live = got != PRT_RAY_BLOCKED;
            if (got == PRT_RAY_ESCAPED) {
                for (uint k = 0u; k < NK; k++)
                    for (uint c = 0u; c < CHANNELS; c++) s_r[lane * ND + k * CHANNELS + c] = prt_y[k];
            } else if (got == PRT_RAY_GATHERED) {
                for (uint i = 0u; i < ND; i++) s_r[lane * ND + i] = prt_r[i];
            }
            if (live) {
                prt_sh_eval(2.0 * dot(n, w) * n - w);
                for (uint l = 0u; l < ORDER; l++)
                    for (uint j = l * l; j < (l + 1u) * (l + 1u); j++) s_p[lane * NK + j] = phi[l] * prt_y[j];
            }
        }
        if (!live) {
            for (uint j = 0u; j < NK; j++) s_p[lane * NK + j] = 0.0;
            for (uint i = 0u; i < ND; i++) s_r[lane * ND + i] = 0.0;
        }
        barrier();
        uint count = min(PRT_BAKE_LOCAL, pc.rays - base);
        for (uint q = 0u; q < PER_LANE; q++) {
            uint en = lane + q * PRT_BAKE_LOCAL;
            if (en >= NE) break;
            float sum = 0.0;
            if (en < NM) {
                uint j = en / ND, i = en - j * ND;
                for (uint d = 0u; d < count; d++) sum += s_p[d * NK + j] * s_r[d * ND + i];
            } else {
                uint i = en - NM;
                for (uint d = 0u; d < count; d++) sum += s_r[d * ND + i];
            }
            acc[q] += sum;
        }
        barrier();
    }
    float inv = 1.0 / float(pc.rays), scale = PI_F / float(pc.rays);
    for (uint q = 0u; q < PER_LANE; q++) {
        uint en = lane + q * PRT_BAKE_LOCAL;
        if (en >= NE) break;
        if (en < NM) out_m[local_v * NM + en] = acc[q] * scale;
        else out_t[local_v * ND + en - NM] = acc[q] * inv;
    }
}
