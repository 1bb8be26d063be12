// The traced kernels' counting, shared by bench/roofline_bake.c (the traversal, the Haar bake, the diffuse bake's
// passes) and bench/roofline_glossy.c (the glossy bakes): the per-ray, per-visit and per-test FLOPs of the traversal
// (derivations: roofline_bake.c's header), the C twin's counts of the very rays a kernel traces, and the row that
// reports them next to the measurement (docs/benchmarks.md "Roofline").
#pragma once
#include "passes/prt_bake_kernel.h"
#include "prt/prt.h"
#include "roofline.h"
#include "rt/bvh_count.h"
#include "scene/scene.h"

#define F_PREPARE 10.0
#define F_NODE 26.0
#define F_TRI_TEST 36.0
#define F_TRI_HIT 41.0
#define F_DIRECTION 52.0
#define F_OFFSET 6.0       // rt_offset_ray near the origin: n scaled (3 mul) and added (3); per invocation and vertex
#define F_HIT_NORMAL 29.0  // gather: rt_tri_normal (edges 6, cross 9, normalize 9) and its dot with w (5)
#define F_GATHER_HIT 17.0  // gather: b0 (2) and the albedo interpolated (15); then 7 per transport element (below)

// What the C twin counted for one kernel's rays.
typedef struct roofline_traced_work {
    rt_trace_counts c;
    uint64_t escaped, gathered, blocked;  // bake rays by what they brought (prt_bake.glsl prt_incident)
    uint64_t nodes_touched, tris_touched, hit_vertices, hit_prims;
} roofline_traced_work;

// prt_sh_eval of order L (prt_sh.glsl).
double roofline_sh_eval_flop(int order);
// The walk's FLOPs: set-up per ray, per node visit, per triangle test and hit.
double roofline_traversal_flop(const rt_trace_counts *c);
// Around the counting: the touched sets allocated, then counted and freed.
void roofline_work_begin(roofline_traced_work *w, const rt_bvh *bvh);
void roofline_work_end(roofline_traced_work *w, const rt_bvh *bvh);
// Compulsory BVH bytes: every touched node (64 B) and triangle (48 B) once.
double roofline_bvh_bytes(const roofline_traced_work *w);
// The rays of vertices [0, count) of a prt_bake pass `trace` (prt_direction of s's seed, rt_offset_ray origins)
// through the C twin: what each brought, and its traversal.
void roofline_bake_count(const prt_mesh *m, const rt_bvh *bvh, const prt_settings *s, prt_trace trace, uint32_t count,
                         roofline_traced_work *w);
// The row of a traced kernel (open: the caller has written its sizes): the counts, the measurement, rays per second
// and the visit traffic (64 B per node visit and 48 B per triangle test, plus extra_visit_bytes). Ends the row.
void roofline_traced_row(bench *b, const char *kernel, const roofline_probes *p, const roofline_kernel *k, const roofline_traced_work *w,
                         double flop, double bytes, double extra_visit_bytes, roofline_span *sp);

// A prt_bake_kernel's run over vertices [0, count) (roofline_kernel's record and collect).
typedef struct roofline_bake_run {
    prt_bake_kernel *k;
    uint32_t count;
} roofline_bake_run;
void roofline_bake_record(gpu_context *ctx, VkCommandBuffer cmd, void *user);
double roofline_bake_collect(gpu_context *ctx, void *user);

// The glossy bakes' rows (roofline_glossy.c: Phong and the glTF BRDF) on the bake mesh m of scene sc and its BVH:
// vertices [0, count).
void roofline_measure_glossy(bench *b, const roofline_probes *p, roofline_span *sp, const char *scene_name, const scene *sc,
                             const prt_mesh *m, const rt_bvh *bvh, uint32_t count);
// The Haar interreflection's gather kernel on the product's gather matrix of the built-in cornell
// (roofline_haar_gather.c).
void roofline_measure_haar_gather(bench *b, const roofline_probes *p, roofline_span *sp);
