// Suite roofline's Haar interreflection gather (roofline.h; docs/benchmarks.md "Roofline"): prt_haar_gather.comp,
// one bounce g_1 = g_0 + G g_0 over every cube texel, on the product's own gather matrix G: the interreflected Haar
// bake (prt_haar_bounce_bake_with, its C rays) hands G to this file's gather hook, which uploads it as
// src/passes/prt_haar_bounce_gpu.c does (one texel chunk of all N texels), times the dispatch over every vertex and
// returns the kernel's result as the bake's field (with one bounce the previous field is g_0 in every channel, so the
// timed dispatch computes exactly what the hook must give). The pipeline is set up from the shader's interface in
// shared.h (PRT_HAAR_GATHER_BIND_*, prt_haar_bake_push), as that pass keeps its own to itself.
//
// Counted from the shader: per invocation (texel t, vertex v) and entry e of G's row v, a mul and an add per colour
// whose weight is not zero (zero weights are skipped): 2 x (the non-zero weights of G) x N FLOP in all. Bytes: the
// row offsets (4 (V + 1)), the entries' vertex (4 B) and RGB weight (12 B), g_0 (4 V N), of the previous field the
// rows of the distinct vertices G gathers from (12 N each), the field written (12 V N).
// The mesh is the built-in cornell (a small mesh: the C rays and G of a larger one would dominate a smoke run).
#include <stdio.h>
#include <stdlib.h>

#include "core/util.h"
#include "prt/prt_haar.h"
#include "roofline_traced.h"
#include "scene/scene.h"
#include "shaders_gen.h"
#include "shared.h"

#define GATHER_SCOPES(X) X(GATHER_DISPATCH, "roofline.haar_gather")
#define X_ENUM(id, name) id,
enum { GATHER_SCOPES(X_ENUM) GATHER_SCOPE_COUNT };
#undef X_ENUM
#define X_NAME(id, name) name,
static const char *const gather_scope_names[GATHER_SCOPE_COUNT] = {GATHER_SCOPES(X_NAME)};
#undef X_NAME

typedef struct gather_run {
    bench *b;
    const roofline_probes *p;
    roofline_span *sp;
    gpu_pipeline pipe;
    gpu_timer timer;
    gpu_buffer start, u, w, g0, prev, cur;
    uint32_t nv, nt;
    bool tried, measured;  // the row's measurement was attempted (it then says itself when it failed), succeeded
} gather_run;

static void gather_record(gpu_context *ctx, VkCommandBuffer cmd, void *user)
{
    gather_run *g = user;
    gpu_timer_frame_begin(ctx, &g->timer, cmd);
    gpu_descriptor d[6] = {{.binding = PRT_HAAR_GATHER_BIND_START, .buffer = &g->start}, {.binding = PRT_HAAR_GATHER_BIND_U, .buffer = &g->u},
                           {.binding = PRT_HAAR_GATHER_BIND_W, .buffer = &g->w},         {.binding = PRT_HAAR_GATHER_BIND_G0, .buffer = &g->g0},
                           {.binding = PRT_HAAR_GATHER_BIND_PREV, .buffer = &g->prev},   {.binding = PRT_HAAR_GATHER_BIND_CUR, .buffer = &g->cur}};
    prt_haar_bake_push push = {.first_vertex = 0, .texels = g->nt};
    gpu_timer_begin(ctx, &g->timer, cmd, GATHER_DISPATCH);
    // The previous run wrote the same field: order its writes before this run's (both barriers inside the scope, as
    // prt_bake_kernel_record's: lavapipe takes its timestamps where the work is flushed).
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                       VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
    gpu_bind(ctx, cmd, &g->pipe, d, 6);
    gpu_push_constants(cmd, &g->pipe, &push, sizeof push);
    vkCmdDispatch(cmd, gpu_groups(g->nt, PRT_HAAR_BAKE_LOCAL), g->nv, 1);
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                       VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_2_COPY_BIT | VK_PIPELINE_STAGE_2_HOST_BIT,
                       VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT | VK_ACCESS_2_TRANSFER_READ_BIT | VK_ACCESS_2_HOST_READ_BIT);
    gpu_timer_end(ctx, &g->timer, cmd, GATHER_DISPATCH);
}

static double gather_collect(gpu_context *ctx, void *user)
{
    gather_run *g = user;
    gpu_timer_collect(ctx, &g->timer);
    return gpu_timer_ms(&g->timer, GATHER_DISPATCH);
}

static bn_result gather_setup(gpu_context *ctx, gather_run *g, const prt_haar_gather_matrix *m)
{
    const uint32_t nv = m->vertex_count, nt = m->texel_count;
    const uint64_t entries = m->start[nv], field = (uint64_t)nv * 3 * nt;
    if (field * 4 > ctx->props.limits.maxStorageBufferRange || entries >= UINT32_MAX) return BN_EINPUT;
    uint32_t *start = bn_xcalloc((size_t)nv + 1, sizeof *start);
    float *g0 = bn_xcalloc((size_t)nv * nt, sizeof *g0), *prev = bn_xcalloc(field, sizeof *prev);
    for (uint32_t v = 0; v <= nv; v++) start[v] = (uint32_t)m->start[v];
    for (uint32_t v = 0; v < nv; v++)
        for (uint32_t t = 0; t < nt; t++) {
            g0[(size_t)v * nt + t] = (float)m->g0[(size_t)v * nt + t];
            for (int c = 0; c < 3; c++) prev[((size_t)v * 3 + c) * nt + t] = g0[(size_t)v * nt + t];
        }
    gpu_binding bind[6];
    for (uint32_t i = 0; i < 6; i++) bind[i] = (gpu_binding){i, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER};
    const shader_blob *cs = &shader_blobs[SHADER_prt_haar_gather_comp];
    bn_result r = gpu_compute_pipeline_create(ctx, &(gpu_compute_desc){.name = "roofline.haar_gather", .shader = {cs->name, cs->code, cs->size},
                                                                       .bindings = bind, .binding_count = 6, .push_size = sizeof(prt_haar_bake_push)},
                                              &g->pipe);
    if (!r) r = gpu_timer_create(ctx, &(gpu_timer_desc){.name = "roofline.haar_gather", .scope_names = gather_scope_names,
                                                        .scope_count = GATHER_SCOPE_COUNT}, &g->timer);
    if (!r) r = gpu_storage_buffer_create(ctx, "roofline.gather_start", start, ((uint64_t)nv + 1) * 4, &g->start);
    if (!r) r = gpu_storage_buffer_create(ctx, "roofline.gather_u", entries ? m->u : NULL, entries ? entries * 4 : 16, &g->u);
    if (!r) r = gpu_storage_buffer_create(ctx, "roofline.gather_w", entries ? m->w : NULL, entries ? entries * 12 : 16, &g->w);
    if (!r) r = gpu_storage_buffer_create(ctx, "roofline.gather_g0", g0, (uint64_t)nv * nt * 4, &g->g0);
    if (!r) r = gpu_storage_buffer_create(ctx, "roofline.gather_prev", prev, field * 4, &g->prev);
    if (!r) r = gpu_storage_buffer_create(ctx, "roofline.gather_cur", NULL, field * 4, &g->cur);
    free(start), free(g0), free(prev);
    return r;
}

// prt_haar_bounce_hooks.gather: the row, then the timed kernel's field as the bake's g_1.
static bn_result gather_hook(void *user, const prt_haar_gather_matrix *m, int bounces, float *out, prt_haar_step *step)
{
    gather_run *g = user;
    gpu_context *ctx = g->b->ctx;
    bench *b = g->b;
    BN_CHECK(bounces == 1);
    g->nv = m->vertex_count, g->nt = m->texel_count;
    const uint64_t entries = m->start[g->nv];
    double weights = 0, sources = 0;
    uint8_t *from = bn_xcalloc(g->nv ? g->nv : 1, 1);
    for (uint64_t e = 0; e < entries; e++) {
        for (int c = 0; c < 3; c++) weights += m->w[3 * e + c] != 0;
        from[m->u[e]] = 1;
    }
    for (uint32_t v = 0; v < g->nv; v++) sources += from[v];
    free(from);
    bench_param_num(b, "vertices", g->nv);
    bench_param_num(b, "texels", g->nt);
    bench_param_num(b, "gather_entries", (double)entries);
    bench_param_num(b, "gather_entries_per_vertex", g->nv ? (double)entries / g->nv : 0);
    bench_param_num(b, "source_vertices", sources);
    bn_result r = gather_setup(ctx, g, m);
    if (r) return r;
    const double n = g->nt, v = g->nv;
    const double flop = 2 * weights * n, bytes = 4 * (v + 1) + 16.0 * (double)entries + 4 * v * n + 12 * sources * n + 12 * v * n;
    roofline_timing t = {0};
    g->tried = true;
    g->measured = roofline_kernel_measure(b, "prt_haar_gather", g->p, &(roofline_kernel){gather_record, gather_collect, g}, flop, bytes, g->sp, &t);
    roofline_timing_free(&t);
    prt_haar_step_update(step, 1);
    return g->measured ? gpu_buffer_readback(ctx, &g->cur, 0, out, (uint64_t)g->nv * 3 * g->nt * 4) : BN_EFAIL;
}

void roofline_measure_haar_gather(bench *b, const roofline_probes *p, roofline_span *sp)
{
    gpu_context *ctx = b->ctx;
    scene sc;
    if (scene_builtin("cornell", &sc)) return;
    prt_haar_settings s;
    prt_haar_settings_default(&s, PRT_INTERREFLECTED);
    s.bounces = 1, s.cube_size = b->smoke ? 8 : 32, s.max_edge_m = 0;
    prt_haar_data d = {.settings = s};
    gather_run g = {.b = b, .p = p, .sp = sp};
    bench_begin(b, "roofline.kernel");
    bench_param_str(b, "scene", "cornell");
    bench_param_num(b, "cube_size", s.cube_size);
    bench_param_num(b, "bounces", 1);
    bench_param_str(b, "gather_matrix", "the product's (prt_haar_bounce_bake_with, C rays)");
    bn_result r = prt_mesh_build(&sc, 0, 0, &d.mesh);
    if (!r) r = prt_haar_bounce_bake_with(&d, &s, &(prt_haar_bounce_hooks){.gather = gather_hook, .user = &g, .report = {.quiet = true}}, NULL);
    if (!g.tried) {
        bench_param_str(b, "kernel", "prt_haar_gather");
        bench_failed(b, r ? "the interreflected Haar bake or the gather kernel's set-up failed" : "the gather hook was not called");
    }
    bench_end(b);
    gpu_buffer *all[] = {&g.start, &g.u, &g.w, &g.g0, &g.prev, &g.cur};
    for (size_t i = 0; i < sizeof all / sizeof *all; i++) gpu_buffer_destroy(ctx, all[i]);
    gpu_timer_destroy(ctx, &g.timer);
    gpu_pipeline_destroy(ctx, &g.pipe);
    prt_haar_data_free(&d);
    scene_free(&sc);
}
