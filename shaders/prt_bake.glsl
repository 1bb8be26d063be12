// The PRT bake's per-ray work, shared by prt_bake.comp (diffuse) and prt_bake_glossy.comp: stratified directions,
// the SH basis (prt_sh.glsl), the ray, and R(w) (src/prt/prt.h gives the estimators; src/prt/prt_ref.c prt_cpu_bake_vertex is the
// C twin, operation for operation). Include only, after defining nothing: the bindings come from shared.h.
#ifndef PRT_BAKE_GLSL
#define PRT_BAKE_GLSL

#include "shared.h"
#define RT_NODES_BINDING PRT_BAKE_BIND_NODES
#define RT_TRIS_BINDING PRT_BAKE_BIND_TRIS
#include "rt_bvh.glsl"

const float PI_F = 3.14159265358979323846;

layout(constant_id = 0) const uint ORDER = 3;
layout(constant_id = 1) const uint CHANNELS = 1;
layout(constant_id = 2) const uint TRACE = PRT_BAKE_TRACE_ANY;
const uint NK = ORDER * ORDER;
const uint ND = NK * CHANNELS;

layout(push_constant) uniform Push { prt_bake_push pc; };
layout(std430, binding = PRT_BAKE_BIND_VERTICES) readonly buffer Vertices { prt_bake_vertex verts[]; };
layout(std430, binding = PRT_BAKE_BIND_INDICES) readonly buffer Indices { uint tri_indices[]; };
layout(std430, binding = PRT_BAKE_BIND_SH) readonly buffer ShTable { float sh_c[]; };
layout(std430, binding = PRT_BAKE_BIND_PREV + 0) readonly buffer Prev0 { float d[]; } prev0;
layout(std430, binding = PRT_BAKE_BIND_PREV + 1) readonly buffer Prev1 { float d[]; } prev1;
layout(std430, binding = PRT_BAKE_BIND_PREV + 2) readonly buffer Prev2 { float d[]; } prev2;
layout(std430, binding = PRT_BAKE_BIND_PREV + 3) readonly buffer Prev3 { float d[]; } prev3;
layout(std430, binding = PRT_BAKE_BIND_PREV + 4) readonly buffer Prev4 { float d[]; } prev4;
layout(std430, binding = PRT_BAKE_BIND_PREV + 5) readonly buffer Prev5 { float d[]; } prev5;
layout(std430, binding = PRT_BAKE_BIND_PREV + 6) readonly buffer Prev6 { float d[]; } prev6;
layout(std430, binding = PRT_BAKE_BIND_PREV + 7) readonly buffer Prev7 { float d[]; } prev7;

// Element e of the previous pass's transport of vertex v (chunked: no binding exceeds maxStorageBufferRange).
float prev_at(uint v, uint e)
{
    uint c = v / pc.chunk_vertices;
    uint i = (v - c * pc.chunk_vertices) * ND + e;
    switch (c) {
    case 0u: return prev0.d[i];
    case 1u: return prev1.d[i];
    case 2u: return prev2.d[i];
    case 3u: return prev3.d[i];
    case 4u: return prev4.d[i];
    case 5u: return prev5.d[i];
    case 6u: return prev6.d[i];
    default: return prev7.d[i];
    }
}

// pcg3d, Jarzynski & Olano 2020 (prt.h prt_pcg3d).
uvec3 prt_pcg3d(uvec3 v)
{
    v = v * 1664525u + 1013904223u;
    v.x += v.y * v.z;
    v.y += v.z * v.x;
    v.z += v.x * v.y;
    v ^= v >> 16u;
    v.x += v.y * v.z;
    v.y += v.z * v.x;
    v.z += v.x * v.y;
    return v;
}

// Duff et al. 2017 frame (core/vmath.h v3_frame).
void prt_frame(vec3 n, out vec3 t, out vec3 b)
{
    float s = (floatBitsToUint(n.z) & 0x80000000u) != 0u ? -1.0 : 1.0;
    float a = -1.0 / (s + n.z);
    float c = n.x * n.y * a;
    t = vec3(1.0 + s * n.x * n.x * a, s * c, -s * n.x);
    b = vec3(c, s + n.y * n.y * a, -n.y);
}

// Direction s of vertex v (prt.h prt_direction): jittered stratum, concentric disk, cosine-weighted lift.
vec3 prt_direction(uint v, uint s, vec3 n)
{
    uvec3 h = prt_pcg3d(uvec3(v, s, pc.seed));
    float xi1 = float(h.x >> 8u) * (1.0 / 16777216.0), xi2 = float(h.y >> 8u) * (1.0 / 16777216.0);
    float u = (float(s % pc.sx) + xi1) / float(pc.sx), w = (float(s / pc.sx) + xi2) / float(pc.sy);
    float a = 2.0 * u - 1.0, b = 2.0 * w - 1.0;
    float r, phi;
    if (a == 0.0 && b == 0.0) {
        r = 0.0;
        phi = 0.0;
    } else if (a * a > b * b) {
        r = a;
        phi = (PI_F / 4.0) * (b / a);
    } else {
        r = b;
        phi = PI_F / 2.0 - (PI_F / 4.0) * (a / b);
    }
    float dx = r * cos(phi), dy = r * sin(phi);
    float dz = sqrt(max(0.0, 1.0 - dx * dx - dy * dy));
    vec3 t, bt;
    prt_frame(n, t, bt);
    return t * dx + bt * dy + n * dz;
}

#include "prt_sh.glsl"

// What one ray brings (the R(w) of src/prt/prt.h) for vertex v along w from org:
//   PRT_RAY_BLOCKED  R = 0 (an any-hit ray that hit something, or a back face)
//   PRT_RAY_ESCAPED  R = Y(w), in prt_y
//   PRT_RAY_GATHERED R = a_h prev(h), interpolated with the hit's barycentrics, in prt_r[0 .. ND)
const uint PRT_RAY_BLOCKED = 0u, PRT_RAY_ESCAPED = 1u, PRT_RAY_GATHERED = 2u;
float prt_r[300];
uint prt_incident(vec3 org, vec3 w)
{
    bool escaped = true;
    rt_hit hit;
    uint tri = RT_NO_HIT;
    if (TRACE == PRT_BAKE_TRACE_ANY) escaped = !rt_any_hit(org, w, 0.0, 1.0 / 0.0);
    else if (TRACE == PRT_BAKE_TRACE_GATHER) escaped = !rt_closest_hit(org, w, 0.0, 1.0 / 0.0, hit, tri);
    if (escaped) {
        prt_sh_eval(w);
        return PRT_RAY_ESCAPED;
    }
    if (TRACE != PRT_BAKE_TRACE_GATHER || dot(rt_tri_normal(tri), w) >= 0.0) return PRT_RAY_BLOCKED;
    uint i0 = tri_indices[3u * hit.prim], i1 = tri_indices[3u * hit.prim + 1u], i2 = tri_indices[3u * hit.prim + 2u];
    float b0 = 1.0 - hit.u - hit.v, b1 = hit.u, b2 = hit.v;
    vec3 a = b0 * verts[i0].albedo_exponent.rgb + b1 * verts[i1].albedo_exponent.rgb + b2 * verts[i2].albedo_exponent.rgb;
    for (uint k = 0u; k < NK; k++)
        for (uint c = 0u; c < CHANNELS; c++) {
            uint e = k * CHANNELS + c;
            prt_r[e] = a[c] * (b0 * prev_at(i0, e) + b1 * prev_at(i1, e) + b2 * prev_at(i2, e));
        }
    return PRT_RAY_GATHERED;
}

#endif
