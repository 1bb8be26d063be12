#version 460
#extension GL_GOOGLE_include_directive : require
// Interreflected Haar bake, the rays (src/passes/prt_haar_bounce_gpu.h; C twin: trace_vertex in
// src/prt/prt_haar_bounce.c, which folds these hits into the gather matrix): one invocation per (cube texel t,
// vertex v of the batch), the closest hit from rt_offset_ray(p, n) along the table's w_t where the float
// n.w_t > -PRT_HAAR_TRACE_SLACK, else a miss record the fold does not read. A workgroup takes 64 neighbouring
// texels of one vertex: neighbouring directions, coherent rays.
#include "shared.h"
#define RT_NODES_BINDING PRT_HAAR_BIND_NODES
#define RT_TRIS_BINDING PRT_HAAR_BIND_TRIS
#include "rt_bvh.glsl"

layout(local_size_x = PRT_HAAR_BAKE_LOCAL) in;
layout(push_constant) uniform Push { prt_haar_bake_push pc; };
layout(std430, binding = PRT_HAAR_BIND_VERTICES) readonly buffer Vertices { prt_bake_vertex verts[]; };
layout(std430, binding = PRT_HAAR_BIND_TEXELS) readonly buffer Texels { vec4 texel[]; };
layout(std430, binding = PRT_HAAR_BIND_OUT) writeonly buffer Out { rt_hit hits[]; };

void main()
{
    uint t = gl_GlobalInvocationID.x, local_v = gl_WorkGroupID.y;
    if (t >= pc.texels) return;
    uint v = pc.first_vertex + local_v;
    vec3 p = verts[v].position.xyz, n = verts[v].normal.xyz;
    vec3 w = texel[t].xyz;
    rt_hit h;
    h.t = 0.0;
    h.u = 0.0;
    h.v = 0.0;
    h.prim = RT_NO_HIT;
    uint tri;
    if (dot(n, w) > -PRT_HAAR_TRACE_SLACK) rt_closest_hit(rt_offset_ray(p, n), w, 0.0, 1.0 / 0.0, h, tri);
    hits[local_v * pc.texels + t] = h;
}
