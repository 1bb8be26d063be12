// BVH traversal in GLSL: the twin of src/rt/bvh_trace.c (same loop, same order of tests). Include only.
// The including shader includes shared.h first and defines the bindings of the two BVH storage buffers:
//   #include "shared.h"
//   #define RT_NODES_BINDING 0    // rt_node[], bvh.nodes
//   #define RT_TRIS_BINDING 1     // rt_tri[], bvh.tris
//   #define RT_SET 0              // optional, default 0
//   #include "rt_bvh.glsl"
// It then calls rt_closest_hit / rt_any_hit. The device needs shaderFloat64 unless RT_NO_FP64 is defined
// (see rt_ray.glsl).
//
// "While-while" traversal (Aila & Laine 2009, "Understanding the Efficiency of Ray Traversal on GPUs"): an inner
// loop walks inner nodes, testing both child boxes, going on with the nearer child that is hit and pushing the
// other, until it reaches a leaf; then the leaf's (at most RT_MAX_LEAF) triangles are tested and the next
// reference is popped. Invocations that reach a leaf early wait in the inner loop for the others, so node and
// triangle work each run with most SIMD lanes active (on lavapipe this was 20-30 % faster than one loop doing
// either per iteration, in A/B runs). No recursion, a fixed stack of RT_STACK_SIZE entries that the builder
// guarantees is enough (docs/rt.md).
#ifndef RT_BVH_GLSL
#define RT_BVH_GLSL

#if !defined(RT_NODES_BINDING) || !defined(RT_TRIS_BINDING)
#error "define RT_NODES_BINDING and RT_TRIS_BINDING before including rt_bvh.glsl"
#endif
#ifndef RT_SET
#define RT_SET 0
#endif

#include "rt_ray.glsl"

layout(std430, set = RT_SET, binding = RT_NODES_BINDING) readonly buffer rt_nodes_buffer { rt_node rt_nodes[]; };
layout(std430, set = RT_SET, binding = RT_TRIS_BINDING) readonly buffer rt_tris_buffer { rt_tri rt_tris[]; };

vec3 rt_tri_v0(uint tri) { return rt_tris[tri].v0.xyz; }
vec3 rt_tri_v1(uint tri) { return rt_tris[tri].v1.xyz; }
vec3 rt_tri_v2(uint tri) { return vec3(rt_tris[tri].v2x, rt_tris[tri].v2y, rt_tris[tri].v2z); }

// The traversal; tri = leaf-order index of the hit triangle (for rt_tri_point/rt_tri_normal).
bool rt_traverse(vec3 org, vec3 dir, float tmin, float tmax, bool any_hit, out rt_hit hit, out uint tri)
{
    rt_ray_pre r = rt_ray_prepare(org, dir, tmin);
    uint stack[RT_STACK_SIZE];
    uint sp = 0u, ref = 0u; // node 0, the root, is always an inner node
    hit.t = 0.0;
    hit.u = 0.0;
    hit.v = 0.0;
    hit.prim = RT_NO_HIT;
    tri = RT_NO_HIT;
    bool done = false;
    for (;;) {
        // Inner nodes until this lane reaches a leaf (or runs out): lanes stay together in this loop.
        while ((ref & RT_LEAF_BIT) == 0u) {
            rt_node n = rt_nodes[ref];
            float tn0, tn1;
            bool h0 = rt_box_hit(r, vec3(n.c0_xy.x, n.c0_xy.z, n.c01_z.x), vec3(n.c0_xy.y, n.c0_xy.w, n.c01_z.y), tmax, tn0);
            bool h1 = rt_box_hit(r, vec3(n.c1_xy.x, n.c1_xy.z, n.c01_z.z), vec3(n.c1_xy.y, n.c1_xy.w, n.c01_z.w), tmax, tn1);
            if (h0 && h1) {
                bool swap = tn1 < tn0;
                stack[sp++] = swap ? n.child.x : n.child.y;
                ref = swap ? n.child.y : n.child.x;
            } else if (h0 || h1) {
                ref = h0 ? n.child.x : n.child.y;
            } else if (sp == 0u) {
                done = true;
                break;
            } else {
                ref = stack[--sp];
            }
        }
        if (done) break;
        uint first = ref & RT_LEAF_FIRST_MASK;
        uint end = first + ((ref >> RT_LEAF_COUNT_SHIFT) & RT_LEAF_COUNT_MASK);
        for (uint i = first; i < end; i++) {
            float t, u, v;
            if (rt_tri_hit(r, rt_tri_v0(i), rt_tri_v1(i), rt_tri_v2(i), tmax, t, u, v)) {
                tmax = t;
                hit.t = t;
                hit.u = u;
                hit.v = v;
                tri = i;
                if (any_hit) {
                    hit.prim = rt_tris[i].prim;
                    return true;
                }
            }
        }
        if (sp == 0u) break;
        ref = stack[--sp];
    }
    if (tri == RT_NO_HIT) return false;
    hit.prim = rt_tris[tri].prim;
    return true;
}

// Closest hit with tmin <= t < tmax (tmin >= 0; dir nonzero, t in units of |dir|); hit.prim = RT_NO_HIT on a miss.
bool rt_closest_hit(vec3 org, vec3 dir, float tmin, float tmax, out rt_hit hit, out uint tri)
{
    return rt_traverse(org, dir, tmin, tmax, false, hit, tri);
}

// Any hit with tmin <= t < tmax (occlusion).
bool rt_any_hit(vec3 org, vec3 dir, float tmin, float tmax)
{
    rt_hit hit;
    uint tri;
    return rt_traverse(org, dir, tmin, tmax, true, hit, tri);
}

// Geometry of a hit triangle by its leaf-order index.
vec3 rt_tri_point(uint tri, float u, float v)
{
    return (1.0 - u - v) * rt_tri_v0(tri) + u * rt_tri_v1(tri) + v * rt_tri_v2(tri);
}
vec3 rt_tri_normal(uint tri) // unit geometric normal, cross(v1 - v0, v2 - v0)
{
    vec3 v0 = rt_tri_v0(tri);
    return normalize(cross(rt_tri_v1(tri) - v0, rt_tri_v2(tri) - v0));
}

#endif
