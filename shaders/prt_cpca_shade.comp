#version 460
#extension GL_GOOGLE_include_directive : require
// CPCA relighting, step 2 of 2 (src/passes/prt_cpca_render.h, C twin prt_cpca_shade in src/prt/prt_cpca.c): per
// vertex p of cluster c, out_r = proj[c, 0, r] + sum_j w_pj proj[c, 1 + j, r] (j ascending, as the twin). Row 0 is
// D, the diffuse radiance per unit albedo; glossy rows 1 + j are the transferred coefficients c_j = (M l)_j, kept for
// per-pixel shading and, for per-vertex shading, evaluated towards the camera: S = sum_j c_j Y_j(o). The layout of
// PRT_BIND_SHADED is the SH renderer's (shared.h PRT_SHADED_STRIDE). ORDER (prt_render.glsl) is L for glossy.
#include "prt_render.glsl"

layout(local_size_x = PRT_SHADE_LOCAL) in;
layout(std430, binding = PRT_CPCA_BIND_PROJ) readonly buffer Proj { vec4 proj[]; };
layout(std430, binding = PRT_CPCA_BIND_CLUSTER) readonly buffer Cluster { uint cluster[]; };
layout(std430, binding = PRT_CPCA_BIND_WEIGHTS) readonly buffer Weights { float w[]; };
layout(std430, binding = PRT_BIND_SHADED) writeonly buffer Shaded { vec4 shaded[]; };
layout(std430, binding = PRT_BIND_VERTICES) readonly buffer Vertices { float vdata[]; };
layout(push_constant) uniform Push { prt_cpca_params cp; };

// The 16-bit form (PRT_CPCA_FLAG_Q16, prt_cpca.h prt_cpca_q16): `cluster` holds the packed uint16 records
// [vertex][1 + n'] (the cluster index, then the int16 weights) two to a word, low half first; `w` the scales s_cj.
uint half_at(uint i)
{
    const uint word = cluster[i >> 1u];
    return (i & 1u) != 0u ? word >> 16u : word & 0xFFFFu;
}

float weight(uint v, uint c, uint j)
{
    if ((cp.flags & PRT_CPCA_FLAG_Q16) == 0u) return w[v * cp.vectors + j];
    const int q = int(half_at(v * (1u + cp.vectors) + 1u + j) << 16u) >> 16; // sign-extended int16
    return float(q) * w[c * cp.vectors + j];
}

vec3 row(uint v, uint c, uint r)
{
    const uint first = c * (1u + cp.vectors);
    vec3 s = proj[first * cp.rows + r].rgb;
    for (uint j = 0u; j < cp.vectors; j++) s += weight(v, c, j) * proj[(first + 1u + j) * cp.rows + r].rgb;
    return s;
}

void main()
{
    const uint v = gl_GlobalInvocationID.x;
    if (v >= cp.vertex_count) return;
    const uint k = (cp.flags & PRT_CPCA_FLAG_Q16) != 0u ? half_at(v * (1u + cp.vectors)) : cluster[v];
    shaded[v * cp.stride] = vec4(row(v, k, 0u), 0.0);
    if (cp.rows == 1u) {
        shaded[v * cp.stride + 1u] = vec4(0.0);
        return;
    }
    const bool pixel = (cp.flags & PRT_CPCA_FLAG_PIXEL) != 0u;
    if (!pixel) prt_sh_eval(normalize(cp.camera.xyz - vec3(vdata[3u * v], vdata[3u * v + 1u], vdata[3u * v + 2u]) * cp.camera.w));
    vec3 s = vec3(0.0);
    for (uint j = 0u; j + 1u < cp.rows; j++) {
        const vec3 c = row(v, k, 1u + j);
        shaded[v * cp.stride + 2u + j] = vec4(c, 0.0);
        if (!pixel) s += c * g_y[j];
    }
    shaded[v * cp.stride + 1u] = vec4(s, 0.0);
}
