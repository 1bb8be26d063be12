// Traversal statistics: the work the binary walk of rt_trace_rays and shaders/rt_bvh.glsl does for given rays,
// counted by the C twin itself (bvh_trace.c: the same loop with counters), so that a GPU kernel's FLOPs and bytes
// can be derived from the node visits and triangle tests of the very rays it traced (bench/roofline_bake.c,
// docs/benchmarks.md "Roofline"). The GPU's division is exact to 2.5 ulp only (rt_ray.glsl), so a ray whose hit
// lies within a few ulp of an edge or of tmax can take another path there: the counts are the GPU's up to those.
#pragma once
#include "rt/bvh.h"

typedef struct rt_trace_counts {
    uint64_t rays, hits;       // rays traced, rays that hit something
    uint64_t node_visits;      // inner nodes visited (each: both child boxes tested)
    uint64_t tri_tests;        // ray/triangle tests
    uint64_t tri_hits;         // tests that reported a hit (closest hit: each one shrinks tmax)
    uint8_t *node_touched;     // optional, node_count bytes: set to 1 for every node visited
    uint8_t *tri_touched;      // optional, tri_count bytes: set to 1 for every triangle tested
} rt_trace_counts;

// One ray through the binary walk (any: stop at the first hit, as rt_any_hit_binary), counted into *c; the result
// and *hit (may be NULL) are rt_closest_hit's or rt_any_hit_binary's. bvh->nodes and tris must be present.
bool rt_trace_count(const rt_bvh *bvh, vec3 org, vec3 dir, float tmin, float tmax, bool any, rt_hit *hit, rt_trace_counts *c);
