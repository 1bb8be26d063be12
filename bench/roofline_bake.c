// Suite roofline's ray-traced kernels (roofline.h; docs/benchmarks.md "Roofline"): the BVH traversal on its own
// (rt_trace.comp, any hit and closest hit, on the PRT bake's kind of rays), the Haar bake's visibility kernel
// (prt_haar_bake.comp, shadowed and unshadowed) and its bounce rays (prt_haar_hits.comp), and the GPU bake's passes
// (prt_bake.comp: the direct pass shadowed and unshadowed, and a gather pass of interreflection), each timed by GPU
// timestamps in the same run as the probes, on one bake mesh: the shared Suzanne (the bake target of docs/prt.md)
// or, without shared data and in --smoke, the built-in prt-object; then the glossy bakes on the same mesh
// (roofline_glossy.c) and the Haar interreflection's gather (roofline_haar_gather.c).
//
// A traced kernel's work depends on the rays and the tree, so its count is not a formula of the sizes: the C twin of
// the traversal (src/rt/bvh_count.h: the same loop with counters) walks the very rays the kernel traces, on a BVH
// built from the same mesh by the same builder (the kernel's own: the node and triangle counts are checked), and
// counts per ray its inner-node visits, triangle tests and triangle hits, and which nodes and triangles it touched.
// The counting rules of roofline.h then give per ray, per node visit and per triangle test (derivations below,
// read off shaders/rt_ray.glsl, rt_bvh.glsl, prt_bake.glsl, prt_sh.glsl and prt_bake.comp):
//   ray set-up  rt_ray_prepare: the parallel threshold (1 mul), the widened slabs' e (3 mul), 1 / d (3 div),
//               sx, sy, sz (3 div): 10
//   node visit  two slab tests, each t0 and t1 (3 sub + 3 mul each) and tfar * RT_BOX_TFAR_SCALE (1): 26
//   tri test    the edge functions, always evaluated: A, B, C (9 sub), the shear (6 mul + 6 sub), the six products
//               and U, V, W (6 mul + 3 sub), the three uncertainty bounds (2 each): 36. The double re-evaluation
//               of uncertain signs (rare) is not counted.
//   tri hit     the rest, counted for the tests that reported a hit (also run, but not counted, by tests that pass
//               the signs and fail the t range: so the FLOPs are a lower bound): det (2), Az Bz Cz (3), u v (2 div),
//               dB dC (2), t (4), the edges of the bound (4), its gradient (7), dsum (1), dxy (2), dt (14): 41
//   direction   prt_direction: xi (2), the stratum (4), a b (4), a^2 b^2 (2), phi (3: the longer arm), cos sin (2),
//               dx dy (2), dz (5), the Duff frame (13), the lift t dx + b dy + n dz (15): 52
//   SH basis    prt_sh_eval of order L: column 0 (L - 1 steps of 4), column m >= 1: the (c, s) rotation (6), Y_mm
//               (2), and L - 1 - m steps of 4 + 2 (the step and Y_l,+-m)
// Bytes (the compulsory traffic of roofline.h): the nodes (64 B) and triangles (48 B) the walk touched, each once,
// and the kernel's own inputs and outputs. A second figure, visit_bytes, counts 64 B per node visit and 48 B per
// triangle test: the traffic if no visit hit a cache, an upper bound that the caches absorb (its fraction of the
// bandwidth probe can exceed 1).
#include "rt/ray.h" // first: switches FMA contraction off for this file (rt_offset_ray as the bake computes it)

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "passes/prt_bake_kernel.h"
#include "passes/rt_gpu.h"
#include "prt/prt.h"
#include "prt/prt_haar.h"
#include "roofline.h"
#include "roofline_traced.h"
#include "rt/bvh_count.h"
#include "scene/scene.h"
#include "shaders_gen.h"
#include "shared.h"

double roofline_sh_eval_flop(int order)
{
    double f = 4.0 * (order - 1);
    for (int m = 1; m < order; m++) f += 8 + 6.0 * (order - 1 - m);
    return f;
}

double roofline_traversal_flop(const rt_trace_counts *c)
{
    return F_PREPARE * (double)c->rays + F_NODE * (double)c->node_visits + F_TRI_TEST * (double)c->tri_tests +
           F_TRI_HIT * (double)c->tri_hits;
}

static uint64_t count_set(const uint8_t *a, size_t n)
{
    uint64_t k = 0;
    for (size_t i = 0; i < n; i++) k += a[i];
    return k;
}

void roofline_work_begin(roofline_traced_work *w, const rt_bvh *bvh)
{
    memset(w, 0, sizeof *w);
    w->c.node_touched = bn_xcalloc(bvh->node_count ? bvh->node_count : 1, 1);
    w->c.tri_touched = bn_xcalloc(bvh->tri_count ? bvh->tri_count : 1, 1);
}

void roofline_work_end(roofline_traced_work *w, const rt_bvh *bvh)
{
    w->nodes_touched = count_set(w->c.node_touched, bvh->node_count);
    w->tris_touched = count_set(w->c.tri_touched, bvh->tri_count);
    free(w->c.node_touched), free(w->c.tri_touched);
    w->c.node_touched = NULL, w->c.tri_touched = NULL;
}

double roofline_bvh_bytes(const roofline_traced_work *w) { return 64.0 * (double)w->nodes_touched + 48.0 * (double)w->tris_touched; }
static double visit_bytes(const roofline_traced_work *w) { return 64.0 * (double)w->c.node_visits + 48.0 * (double)w->c.tri_tests; }

// The row of a traced kernel: its counts, then the measurement (roofline_write's fields), the rays per second and
// the visit traffic's rate and fraction.
void roofline_traced_row(bench *b, const char *kernel, const roofline_probes *p, const roofline_kernel *k, const roofline_traced_work *w,
                         double flop, double bytes, double extra_visit_bytes, roofline_span *sp)
{
    const double rays = (double)w->c.rays;
    bench_param_str(b, "count_source", rays > 0 ? "the C twin's traversal of the same rays (src/rt/bvh_count.h)" : "no rays traced: per direction");
    bench_param_num(b, "rays_traced", rays);
    if (rays > 0) {
        bench_param_num(b, "node_visits_per_ray", (double)w->c.node_visits / rays);
        bench_param_num(b, "tri_tests_per_ray", (double)w->c.tri_tests / rays);
        bench_param_num(b, "hit_fraction", (double)w->c.hits / rays);
        bench_param_num(b, "nodes_touched", (double)w->nodes_touched);
        bench_param_num(b, "tris_touched", (double)w->tris_touched);
    }
    roofline_timing t = {0};
    if (roofline_kernel_measure(b, kernel, p, k, flop, bytes, sp, &t)) {
        const double s = 1e-3 * roofline_run_ms(&t), vb = visit_bytes(w) + extra_visit_bytes;
        if (rays > 0) bench_param_num(b, "rays_per_s", rays / s);
        bench_param_num(b, "visit_bytes_per_run", vb);
        bench_param_num(b, "visit_bytes_per_s", vb / s);
        bench_param_num(b, "visit_bytes_fraction_of_bandwidth_probe", vb / s / p->bytes_s);
        if (rays > 0) printf("  %-28s %.3f Mrays/s, %.1f node visits and %.1f triangle tests per ray\n", "", rays / s * 1e-6,
                             (double)w->c.node_visits / rays, (double)w->c.tri_tests / rays);
    }
    roofline_timing_free(&t);
    bench_end(b);
}

// ---- the traversal alone (rt_trace.comp) -----------------------------------------------------------------------

typedef struct trace_run {
    rt_gpu_tracer *t;
    const rt_gpu_bvh *g;
    const gpu_buffer *rays, *hits;
    uint32_t count, flags;
} trace_run;

static void trace_record(gpu_context *ctx, VkCommandBuffer cmd, void *user)
{
    trace_run *r = user;
    gpu_timer_frame_begin(ctx, &r->t->timer, cmd);
    gpu_timer_begin(ctx, &r->t->timer, cmd, RT_GPU_SCOPE_TRACE);
    rt_gpu_trace_record(ctx, cmd, r->t, r->g, r->rays, r->hits, 0, r->count, r->flags);
    gpu_timer_end(ctx, &r->t->timer, cmd, RT_GPU_SCOPE_TRACE);
}

static double trace_collect(gpu_context *ctx, void *user)
{
    trace_run *r = user;
    gpu_timer_collect(ctx, &r->t->timer);
    return gpu_timer_ms(&r->t->timer, RT_GPU_SCOPE_TRACE);
}

// Per ray: the rt_ray read (32 B) and the rt_hit written (16 B); the FLOPs are the traversal's.
static void measure_trace(bench *b, const roofline_probes *p, roofline_span *sp, const char *scene_name, const rt_bvh *bvh,
                          const rt_gpu_bvh *g)
{
    gpu_context *ctx = b->ctx;
    const uint32_t n = b->smoke ? 4096 : 1u << 16;
    rt_ray *rays = bn_xcalloc(n, sizeof *rays);
    rt_perf_make_rays(bvh, RT_PERF_VERTEX, n, 1, rays);
    rt_gpu_tracer tr;
    gpu_buffer rb = {0}, hb = {0};
    bool have_t = !rt_gpu_tracer_create(ctx, &tr);
    bool ok = have_t && g && !gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "roofline.rays", .size = (VkDeviceSize)n * sizeof(rt_ray),
                                                                   .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, .data = rays}, &rb) &&
              !gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "roofline.hits", .size = (VkDeviceSize)n * sizeof(rt_hit),
                                                         .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT}, &hb);
    for (int any = 1; any >= 0; any--) {
        const char *kernel = any ? "rt_trace_any" : "rt_trace_closest";
        bench_begin(b, "roofline.kernel");
        bench_param_str(b, "scene", scene_name);
        bench_param_str(b, "rays", "RT_PERF_VERTEX (from mesh vertices, uniform in the hemisphere)");
        bench_param_num(b, "ray_count", n);
        if (!ok) {
            bench_param_str(b, "kernel", kernel);
            bench_failed(b, "the tracer, the BVH or the ray buffers could not be made");
            bench_end(b);
            continue;
        }
        roofline_traced_work w;
        roofline_work_begin(&w, bvh);
        for (uint32_t i = 0; i < n; i++) {
            const rt_ray *r = &rays[i];
            rt_trace_count(bvh, v3(r->org_tmin.x, r->org_tmin.y, r->org_tmin.z), v3(r->dir_tmax.x, r->dir_tmax.y, r->dir_tmax.z),
                           r->org_tmin.w, r->dir_tmax.w, any, NULL, &w.c);
        }
        roofline_work_end(&w, bvh);
        const double flop = roofline_traversal_flop(&w.c), io = 48.0 * n;
        trace_run run = {&tr, g, &rb, &hb, n, any ? RT_TRACE_ANY_HIT : 0};
        roofline_traced_row(b, kernel, p, &(roofline_kernel){trace_record, trace_collect, &run}, &w, flop, io + roofline_bvh_bytes(&w), io, sp);
    }
    gpu_buffer_destroy(ctx, &hb);
    gpu_buffer_destroy(ctx, &rb);
    if (have_t) rt_gpu_tracer_destroy(ctx, &tr);
    free(rays);
}

// ---- the Haar bake's visibility (prt_haar_bake.comp, shadowed and unshadowed) and its bounce rays --------------
// ---- (prt_haar_hits.comp, closest hit) ---------------------------------------------------------------------------

// Set up here from the shaders' interface in shared.h (PRT_HAAR_BIND_*, prt_haar_bake_push, specialization constant
// 0 = the trace kind of prt_haar_bake.comp; prt_haar_hits.comp has none, and a map entry for an id a shader does not
// declare is ignored), as src/passes/prt_haar_bake.c and prt_haar_bounce_gpu.c make them, which keep their pipelines
// to themselves; the BVH buffers are rt_gpu_bvh's (the same rt_node and rt_tri arrays those passes upload).
typedef enum haar_kind { HAAR_SHADOWED, HAAR_UNSHADOWED, HAAR_HITS } haar_kind;
typedef struct haar_bake_run {
    gpu_pipeline pipeline;
    gpu_timer timer;
    const rt_gpu_bvh *g;
    gpu_buffer verts, texels, out;
    uint32_t texel_count, count;
    haar_kind kind;
} haar_bake_run;

#define HAAR_BAKE_SCOPES(X) X(HAAR_BAKE_DISPATCH, "roofline.haar_bake")
#define X_ENUM(id, name) id,
enum { HAAR_BAKE_SCOPES(X_ENUM) HAAR_BAKE_SCOPE_COUNT };
#undef X_ENUM
#define X_NAME(id, name) name,
static const char *const haar_bake_scope_names[HAAR_BAKE_SCOPE_COUNT] = {HAAR_BAKE_SCOPES(X_NAME)};
#undef X_NAME

static void haar_bake_record(gpu_context *ctx, VkCommandBuffer cmd, void *user)
{
    haar_bake_run *h = user;
    gpu_timer_frame_begin(ctx, &h->timer, cmd);
    gpu_descriptor d[5] = {{.binding = PRT_HAAR_BIND_NODES, .buffer = &h->g->nodes},   {.binding = PRT_HAAR_BIND_TRIS, .buffer = &h->g->tris},
                           {.binding = PRT_HAAR_BIND_VERTICES, .buffer = &h->verts}, {.binding = PRT_HAAR_BIND_TEXELS, .buffer = &h->texels},
                           {.binding = PRT_HAAR_BIND_OUT, .buffer = &h->out}};
    prt_haar_bake_push push = {.first_vertex = 0, .texels = h->texel_count};
    gpu_timer_begin(ctx, &h->timer, cmd, HAAR_BAKE_DISPATCH);
    // The previous run wrote the same output: order its writes before this run's. Both barriers inside the scope,
    // as prt_bake_kernel_record's (lavapipe takes its timestamps where the work is flushed).
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                       VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
    gpu_bind(ctx, cmd, &h->pipeline, d, 5);
    gpu_push_constants(cmd, &h->pipeline, &push, sizeof push);
    vkCmdDispatch(cmd, (h->texel_count + PRT_HAAR_BAKE_LOCAL - 1) / PRT_HAAR_BAKE_LOCAL, h->count, 1);
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                       VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
    gpu_timer_end(ctx, &h->timer, cmd, HAAR_BAKE_DISPATCH);
}

static double haar_bake_collect(gpu_context *ctx, void *user)
{
    haar_bake_run *h = user;
    gpu_timer_collect(ctx, &h->timer);
    return gpu_timer_ms(&h->timer, HAAR_BAKE_DISPATCH);
}

static bn_result haar_bake_setup(gpu_context *ctx, const prt_mesh *m, const float *table, haar_bake_run *h)
{
    gpu_binding bind[5];
    for (uint32_t i = 0; i < 5; i++) bind[i] = (gpu_binding){i, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER};
    const uint32_t spec[1] = {h->kind == HAAR_UNSHADOWED ? PRT_BAKE_TRACE_NONE : PRT_BAKE_TRACE_ANY};
    const shader_blob *cs = &shader_blobs[h->kind == HAAR_HITS ? SHADER_prt_haar_hits_comp : SHADER_prt_haar_bake_comp];
    bn_result r = gpu_compute_pipeline_create(ctx, &(gpu_compute_desc){.name = "roofline.haar_bake", .shader = {cs->name, cs->code, cs->size},
                                                                       .bindings = bind, .binding_count = 5, .push_size = sizeof(prt_haar_bake_push),
                                                                       .spec = spec, .spec_count = 1}, &h->pipeline);
    if (!r) r = gpu_timer_create(ctx, &(gpu_timer_desc){.name = "roofline.haar_bake", .scope_names = haar_bake_scope_names,
                                                        .scope_count = HAAR_BAKE_SCOPE_COUNT}, &h->timer);
    prt_bake_vertex *verts = bn_xcalloc(h->count, sizeof *verts);
    for (uint32_t v = 0; v < h->count; v++) {
        const float *p = m->positions + 3 * (size_t)v, *n = m->normals + 3 * (size_t)v;
        verts[v] = (prt_bake_vertex){{p[0], p[1], p[2], 0}, {n[0], n[1], n[2], 0}, {0, 0, 0, 0}};
    }
    const VkBufferUsageFlags u = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
    const VkDeviceSize record = h->kind == HAAR_HITS ? sizeof(rt_hit) : 4; // an rt_hit per ray, else a float per texel
    const VkDeviceSize vbytes = h->count * sizeof *verts, tbytes = 16ull * h->texel_count, obytes = record * h->texel_count * h->count;
    if (!r) r = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "roofline.haar_vertices", .size = vbytes, .usage = u, .data = verts}, &h->verts);
    if (!r) r = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "roofline.haar_texels", .size = tbytes, .usage = u, .data = table}, &h->texels);
    if (!r) r = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "roofline.haar_out", .size = obytes, .usage = u}, &h->out);
    free(verts);
    return r;
}

static void haar_bake_destroy(gpu_context *ctx, haar_bake_run *h)
{
    gpu_buffer_destroy(ctx, &h->out);
    gpu_buffer_destroy(ctx, &h->texels);
    gpu_buffer_destroy(ctx, &h->verts);
    gpu_timer_destroy(ctx, &h->timer);
    gpu_pipeline_destroy(ctx, &h->pipeline);
}

// Per invocation (texel t of vertex v): c = n.w_t (5); shadowed, where c > 0, the origin (F_OFFSET), the ray's
// set-up and walk (any hit), and for a visible texel c Omega_t (1); unshadowed, c Omega_t (1) for every facing texel
// and no ray; the bounce rays (prt_haar_hits.comp), where c > -PRT_HAAR_TRACE_SLACK, the origin and a closest-hit
// walk. Bytes: the vertices' position and normal (32 B), the texel table (16 B per texel), the output (4 B per
// invocation; the hits: an rt_hit, 16 B), the BVH touched.
static void measure_haar_bake(bench *b, const roofline_probes *p, roofline_span *sp, const char *scene_name, const prt_mesh *m,
                              const rt_bvh *bvh, const rt_gpu_bvh *g, haar_kind kind)
{
    static const char *const names[] = {"prt_haar_bake_shadowed", "prt_haar_unshadowed", "prt_haar_hits"};
    const char *kernel = names[kind];
    const uint32_t R = b->smoke ? 8 : 32, texels = 6 * R * R;
    haar_bake_run h = {.g = g, .texel_count = texels, .count = b->smoke ? 16 : 64, .kind = kind};
    if (h.count > m->vertex_count) h.count = m->vertex_count;
    bench_begin(b, "roofline.kernel");
    bench_param_str(b, "scene", scene_name);
    bench_param_num(b, "cube_size", R);
    bench_param_num(b, "vertices", h.count);
    float *table = NULL;
    if (prt_haar_texel_table(R, &table) || haar_bake_setup(b->ctx, m, table, &h)) {
        bench_param_str(b, "kernel", kernel);
        bench_failed(b, "the texel table or the kernel could not be made");
        bench_end(b);
    } else {
        roofline_traced_work w;
        roofline_work_begin(&w, bvh);
        uint64_t traced = 0, facing = 0;
        for (uint32_t v = 0; v < h.count; v++) {
            const float *pp = m->positions + 3 * (size_t)v, *pn = m->normals + 3 * (size_t)v;
            vec3 n = v3(pn[0], pn[1], pn[2]), org = rt_offset_ray(v3(pp[0], pp[1], pp[2]), n);
            for (uint32_t t = 0; t < texels; t++) {
                vec3 e = v3(table[4 * t], table[4 * t + 1], table[4 * t + 2]);
                const float c = v3_dot(n, e);
                facing += c > 0;
                if (kind == HAAR_HITS ? !(c > -PRT_HAAR_TRACE_SLACK) : kind == HAAR_UNSHADOWED || !(c > 0)) continue;
                traced++;
                w.escaped += !rt_trace_count(bvh, org, e, 0, INFINITY, kind == HAAR_SHADOWED, NULL, &w.c);
            }
        }
        roofline_work_end(&w, bvh);
        const double inv = (double)texels * h.count;
        const double lit = kind == HAAR_SHADOWED ? (double)w.escaped : kind == HAAR_UNSHADOWED ? (double)facing : 0;
        const double flop = 5 * inv + F_OFFSET * (double)traced + roofline_traversal_flop(&w.c) + lit;
        const double io = 32.0 * h.count + 16.0 * texels + (kind == HAAR_HITS ? (double)sizeof(rt_hit) : 4) * inv;
        bench_param_num(b, "facing_texels", (double)facing);
        roofline_traced_row(b, kernel, p, &(roofline_kernel){haar_bake_record, haar_bake_collect, &h}, &w, flop,
                            io + roofline_bvh_bytes(&w), io, sp);
    }
    haar_bake_destroy(b->ctx, &h);
    free(table);
}

// ---- the bake's passes (prt_bake.comp) ------------------------------------------------------------------------

// The rays of vertices [0, count) of pass `trace`, through the C twin: what each brought, and its traversal.
void roofline_bake_count(const prt_mesh *m, const rt_bvh *bvh, const prt_settings *s, prt_trace trace, uint32_t count, roofline_traced_work *w)
{
    uint32_t sx, sy;
    prt_strata(s->rays, &sx, &sy);
    uint8_t *hv = bn_xcalloc(m->vertex_count, 1), *hp = bn_xcalloc(m->index_count / 3 + 1, 1);
    for (uint32_t v = 0; v < count; v++) {
        const float *pp = m->positions + 3 * (size_t)v, *pn = m->normals + 3 * (size_t)v;
        vec3 n = v3(pn[0], pn[1], pn[2]), org = rt_offset_ray(v3(pp[0], pp[1], pp[2]), n);
        for (uint32_t si = 0; si < s->rays; si++) {
            vec3 dir = prt_direction(s->seed, v, si, sx, sy, n);
            if (trace == PRT_TRACE_NONE) {
                w->escaped++;
                continue;
            }
            rt_hit hit;
            if (!rt_trace_count(bvh, org, dir, 0, INFINITY, trace == PRT_TRACE_ANY, &hit, &w->c)) {
                w->escaped++;
            } else if (trace != PRT_TRACE_GATHER || v3_dot(rt_prim_normal(bvh, hit.prim), dir) >= 0) {
                w->blocked++;
            } else {
                w->gathered++;
                hp[hit.prim] = 1;
                for (int c = 0; c < 3; c++) hv[m->indices[3 * (size_t)hit.prim + c]] = 1;
            }
        }
    }
    w->hit_vertices = count_set(hv, m->vertex_count);
    w->hit_prims = count_set(hp, m->index_count / 3);
    free(hv), free(hp);
}

// FLOPs of the dispatch: per invocation the origin; per ray the direction and what it brought (shadowed: the
// traversal, then for a visible ray the direction again, the basis and L^2 adds; unshadowed: the basis and the
// adds for every ray; gather: the traversal, an escaped ray's basis and adds (per channel), a hit's normal test,
// and a front-face hit's interpolation of the previous pass (6 per element) and its add); per vertex the sums'
// subgroup reduction (local - 1 adds each), the subgroups' sum (1) and the scaling by 1 / S (1).
static double bake_flop(const prt_settings *s, prt_trace trace, uint32_t count, uint32_t local, const roofline_traced_work *w)
{
    const double nk = (double)s->order * s->order, ch = prt_channels(s), nd = nk * ch, sh = roofline_sh_eval_flop(s->order);
    const double sums = trace == PRT_TRACE_GATHER ? nd : nk;
    double f = F_OFFSET * local * count + (sums * (local - 1 + 2) + 1) * count;
    f += F_DIRECTION * (double)(w->escaped + w->gathered + w->blocked) + roofline_traversal_flop(&w->c);
    if (trace == PRT_TRACE_GATHER) {
        f += (double)w->escaped * (sh + ch * nk) + (double)(w->gathered + w->blocked) * F_HIT_NORMAL;
        f += (double)w->gathered * (F_GATHER_HIT + 7 * nd);
    } else {
        f += (double)w->escaped * ((trace == PRT_TRACE_ANY ? F_DIRECTION : 0) + sh + nk);
    }
    return f;
}

void roofline_bake_record(gpu_context *ctx, VkCommandBuffer cmd, void *user)
{
    roofline_bake_run *r = user;
    prt_bake_kernel_record(ctx, cmd, r->k, 0, r->count);
}

double roofline_bake_collect(gpu_context *ctx, void *user)
{
    roofline_bake_run *r = user;
    gpu_timer_collect(ctx, &r->k->timer);
    return gpu_timer_ms(&r->k->timer, PRT_BAKE_KERNEL_DISPATCH);
}

// One pass's row: vertices [0, count) of m. Bytes: the vertex records (48 B each) and the transport written, the SH
// table (840 B) where the basis is evaluated, the BVH touched; a gather also reads, per distinct hit triangle, its
// indices (12 B) and per distinct vertex of those its albedo (16 B) and previous transport (4 B per element).
static void measure_pass(bench *b, const roofline_probes *p, roofline_span *sp, const char *scene_name, const prt_mesh *m,
                         const rt_bvh *bvh, const prt_settings *s, prt_trace trace, uint32_t count)
{
    static const char *const names[] = {"prt_bake_unshadowed", "prt_bake_shadowed", "prt_bake_gather"};
    const char *kernel = names[trace];
    bench_begin(b, "roofline.kernel");
    bench_param_str(b, "scene", scene_name);
    bench_param_num(b, "mesh_vertices", m->vertex_count);
    bench_param_num(b, "vertices", count);
    bench_param_num(b, "order", s->order);
    bench_param_num(b, "rays_per_vertex", s->rays);
    bench_param_num(b, "channels", prt_channels(s));
    const size_t nd = (size_t)s->order * s->order * prt_channels(s);
    float *prev = trace == PRT_TRACE_GATHER ? bn_xcalloc((size_t)m->vertex_count * nd, sizeof *prev) : NULL;
    for (size_t i = 0; prev && i < (size_t)m->vertex_count * nd; i++) prev[i] = 0.25f; // the cost does not depend on it
    prt_bake_kernel k;
    if (prt_bake_kernel_create(b->ctx, m, s, trace, prev, &k) || k.node_count != bvh->node_count || k.tri_count != bvh->tri_count) {
        bench_param_str(b, "kernel", kernel);
        bench_failed(b, k.pipeline.pipeline ? "the kernel's BVH is not the counted one" : "the bake kernel could not be made");
        bench_end(b);
        prt_bake_kernel_destroy(b->ctx, &k);
        free(prev);
        return;
    }
    bench_param_num(b, "workgroup_invocations", k.local);
    roofline_traced_work w;
    roofline_work_begin(&w, bvh);
    roofline_bake_count(m, bvh, s, trace, count, &w);
    roofline_work_end(&w, bvh);
    const double flop = bake_flop(s, trace, count, k.local, &w);
    double io = 48.0 * count + 4.0 * (double)nd * count + (trace == PRT_TRACE_ANY && !w.escaped ? 0 : 840.0);
    if (trace == PRT_TRACE_GATHER) io += 12.0 * (double)w.hit_prims + (16.0 + 4.0 * (double)nd) * (double)w.hit_vertices;
    roofline_bake_run run = {&k, count};
    roofline_traced_row(b, kernel, p, &(roofline_kernel){roofline_bake_record, roofline_bake_collect, &run}, &w, flop, io + roofline_bvh_bytes(&w),
                        io, sp);
    prt_bake_kernel_destroy(b->ctx, &k);
    free(prev);
}

void roofline_measure_bake(bench *b, const roofline_probes *p, roofline_span *sp)
{
    const char *suz = b->smoke ? NULL : bench_shared(b, "gltf/Suzanne/glTF/Suzanne.gltf");
    const char *name = suz ? "Suzanne" : "prt-object";
    scene sc;
    if (suz ? scene_load(suz, &(scene_load_opts){0}, &sc) : scene_builtin("prt-object", &sc)) return;
    prt_mesh m = {0};
    rt_bvh bvh = {0};
    bool have_bvh = false;
    // The mesh as bakes of it are benchmarked (suite prt: --max-edge 0, no subdivision).
    if (!prt_mesh_build(&sc, 0, 0, &m))
        have_bvh = !rt_bvh_init(&bvh, &(rt_bvh_desc){.name = "roofline bake mesh", .positions = m.positions, .vertex_count = m.vertex_count,
                                                     .indices = m.indices, .tri_count = m.index_count / 3});
    if (have_bvh && bvh.tri_count > 0) {
        rt_gpu_bvh g;
        const bool have_g = !rt_gpu_bvh_create(b->ctx, &bvh, "roofline.bvh", &g);
        measure_trace(b, p, sp, name, &bvh, have_g ? &g : NULL);
        for (haar_kind k = HAAR_SHADOWED; have_g && k <= HAAR_HITS; k++) measure_haar_bake(b, p, sp, name, &m, &bvh, &g, k);
        if (have_g) rt_gpu_bvh_destroy(b->ctx, &g);
        prt_settings s;
        prt_settings_default(&s, PRT_SHADOWED);
        s.order = b->smoke ? 3 : 5, s.rays = b->smoke ? 64 : 1024, s.max_edge_m = 0;
        uint32_t count = b->smoke ? 64 : 512;
        if (count > m.vertex_count) count = m.vertex_count;
        measure_pass(b, p, sp, name, &m, &bvh, &s, PRT_TRACE_ANY, count);
        s.transport = PRT_UNSHADOWED;
        measure_pass(b, p, sp, name, &m, &bvh, &s, PRT_TRACE_NONE, count);
        prt_settings_default(&s, PRT_INTERREFLECTED);
        s.order = b->smoke ? 3 : 5, s.rays = b->smoke ? 64 : 1024, s.max_edge_m = 0, s.bounces = 1;
        measure_pass(b, p, sp, name, &m, &bvh, &s, PRT_TRACE_GATHER, count);
        roofline_measure_glossy(b, p, sp, name, &sc, &m, &bvh, count);
    }
    if (have_bvh) rt_bvh_finish(&bvh);
    prt_mesh_free(&m);
    scene_free(&sc);
    roofline_measure_haar_gather(b, p, sp);
}
