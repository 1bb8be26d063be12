#version 460
#extension GL_GOOGLE_include_directive : require
// Haar transport bake (src/passes/prt_haar_bake.h; C twin prt_haar_cpu_field in src/prt/prt_haar.c): one invocation
// per (cube texel t, vertex v): T_t = V(w_t) max(0, n.w_t) Omega_t with w_t the texel centre and Omega_t its exact
// solid angle (the table), V by an any-hit ray from rt_offset_ray(p, n) (shadowed; unshadowed: V = 1). A workgroup
// takes 64 neighbouring texels of one vertex: neighbouring directions, coherent rays.
#include "shared.h"
#define RT_NODES_BINDING PRT_HAAR_BIND_NODES
#define RT_TRIS_BINDING PRT_HAAR_BIND_TRIS
#include "rt_bvh.glsl"

layout(local_size_x = PRT_HAAR_BAKE_LOCAL) in;
layout(constant_id = 0) const uint TRACE = PRT_BAKE_TRACE_ANY;
layout(push_constant) uniform Push { prt_haar_bake_push pc; };
layout(std430, binding = PRT_HAAR_BIND_VERTICES) readonly buffer Vertices { prt_bake_vertex verts[]; };
layout(std430, binding = PRT_HAAR_BIND_TEXELS) readonly buffer Texels { vec4 texel[]; };
layout(std430, binding = PRT_HAAR_BIND_OUT) writeonly buffer Out { float out_t[]; };

void main()
{
    uint t = gl_GlobalInvocationID.x, local_v = gl_WorkGroupID.y;
    if (t >= pc.texels) return;
    uint v = pc.first_vertex + local_v;
    vec3 p = verts[v].position.xyz, n = verts[v].normal.xyz;
    vec4 e = texel[t];
    float c = dot(n, e.xyz), value = 0.0;
    if (c > 0.0 && (TRACE == PRT_BAKE_TRACE_NONE || !rt_any_hit(rt_offset_ray(p, n), e.xyz, 0.0, 1.0 / 0.0))) value = c * e.w;
    out_t[local_v * pc.texels + t] = value;
}
