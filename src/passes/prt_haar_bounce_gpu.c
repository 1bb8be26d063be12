#include "passes/prt_haar_bounce_gpu.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "passes/prt_haar_bake.h"
#include "passes/prt_haar_transform.h"
#include "rt/bvh.h"
#include "shaders_gen.h"
#include "shared.h"

#define MAX_GROUPS_Y 65535u // maxComputeWorkGroupCount[1] every Vulkan device has

typedef struct bounce_gpu {
    gpu_context *ctx;
    uint32_t texels;
    gpu_buffer nodes, tris, verts, table, hits;
    gpu_pipeline trace, gather;
    uint32_t force_chunk; // prt_haar_bounce_gpu_desc.chunk_texels
    prt_haar_bounce_gpu_stats st;
    prt_haar_transform_pass transform; // the rows' transform (prt_haar_bounce_hooks.transform)
    bool have_transform;
} bounce_gpu;

// The rows' Haar transform of count Omega-weighted fields (prt_haar_bounce_hooks.transform).
static bn_result transform_hook(void *user, const float *fields, uint32_t count, float *coeffs)
{
    bounce_gpu *g = user;
    double ms;
    bn_result r = prt_haar_transform_run(g->ctx, &g->transform, fields, count, coeffs, &ms);
    g->st.transform_gpu_s += ms * 1e-3;
    return r;
}

static bn_result storage(gpu_context *ctx, const char *name, uint64_t size, const void *data, gpu_buffer *out)
{
    return gpu_storage_buffer_create(ctx, name, data, size ? size : 16, out);
}

static bn_result pipeline(gpu_context *ctx, const char *name, const shader_blob *cs, uint32_t bindings, gpu_pipeline *p)
{
    gpu_binding b[6];
    for (uint32_t i = 0; i < bindings; i++) b[i] = (gpu_binding){i, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER};
    return gpu_compute_pipeline_create(ctx, &(gpu_compute_desc){.name = name, .shader = {cs->name, cs->code, cs->size}, .bindings = b,
                                                                .binding_count = bindings, .push_size = sizeof(prt_haar_bake_push)},
                                       p);
}

// The rays of vertices [first, first + count) into rec (prt_haar_bounce_hooks.trace).
static bn_result trace_hook(void *user, uint32_t first, uint32_t count, rt_hit *rec)
{
    bounce_gpu *g = user;
    const uint64_t bytes = (uint64_t)count * g->texels * sizeof(rt_hit);
    gpu_descriptor d[5] = {
        {.binding = PRT_HAAR_BIND_NODES, .buffer = &g->nodes},    {.binding = PRT_HAAR_BIND_TRIS, .buffer = &g->tris},
        {.binding = PRT_HAAR_BIND_VERTICES, .buffer = &g->verts}, {.binding = PRT_HAAR_BIND_TEXELS, .buffer = &g->table},
        {.binding = PRT_HAAR_BIND_OUT, .buffer = &g->hits, .range = bytes}};
    prt_haar_bake_push push = {.first_vertex = first, .texels = g->texels};
    VkCommandBuffer cmd = gpu_cmd_begin(g->ctx, "prt_haar.bounce_rays");
    gpu_label_begin(g->ctx, cmd, "prt_haar.bounce_rays");
    gpu_bind(g->ctx, cmd, &g->trace, d, 5);
    gpu_push_constants(cmd, &g->trace, &push, sizeof push);
    vkCmdDispatch(cmd, gpu_groups(g->texels, PRT_HAAR_BAKE_LOCAL), count, 1);
    // The readback copies what the dispatch wrote.
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                       VK_PIPELINE_STAGE_2_COPY_BIT | VK_PIPELINE_STAGE_2_HOST_BIT, VK_ACCESS_2_TRANSFER_READ_BIT | VK_ACCESS_2_HOST_READ_BIT);
    gpu_label_end(g->ctx, cmd);
    double t0 = time_now_s();
    bn_result r = gpu_cmd_submit_wait(g->ctx, cmd, NULL);
    g->st.trace_gpu_s += time_now_s() - t0;
    return r ? r : gpu_buffer_readback(g->ctx, &g->hits, 0, rec, bytes);
}

// Texels per chunk: one RGB field of every vertex within PRT_HAAR_GATHER_BYTES and one binding, a multiple of the
// workgroup where it can be.
static uint32_t chunk_texels(const gpu_context *ctx, uint32_t nv, uint32_t nt)
{
    uint64_t cap = PRT_HAAR_GATHER_BYTES < ctx->props.limits.maxStorageBufferRange ? PRT_HAAR_GATHER_BYTES : ctx->props.limits.maxStorageBufferRange;
    uint64_t w = cap / ((uint64_t)nv * 3 * sizeof(float));
    if (w >= PRT_HAAR_BAKE_LOCAL) w -= w % PRT_HAAR_BAKE_LOCAL;
    if (w > nt) w = nt;
    return w ? (uint32_t)w : 1;
}

typedef struct gather_buffers {
    gpu_buffer start, u, w, g0, f[2];
} gather_buffers;

// The B bounces of texels [t0, t0 + w): g_0 and the first field (g_0 in every channel) up, then per bounce one submit
// per slice of the vertices (PRT_HAAR_GATHER_SLICES of them, so the progress moves within a chunk and no submit runs
// long), the last field into stage (V x 3 x w). The barrier after each slice orders it before every later submit's
// dispatches on the queue (a barrier's second scope is everything after it in submission order).
static bn_result gather_chunk(bounce_gpu *g, gather_buffers *b, const prt_haar_gather_matrix *m, int bounces, uint32_t t0,
                              uint32_t w, float *stage, prt_haar_step *step)
{
    const uint32_t nv = m->vertex_count, nt = m->texel_count;
    for (uint32_t v = 0; v < nv; v++)
        for (uint32_t t = 0; t < w; t++) stage[(size_t)v * w + t] = (float)m->g0[(size_t)v * nt + t0 + t];
    bn_result r = gpu_buffer_upload(g->ctx, &b->g0, 0, stage, (uint64_t)nv * w * sizeof(float));
    for (uint32_t v = 0; v < nv; v++)
        for (int c = 0; c < 3; c++)
            for (uint32_t t = 0; t < w; t++) stage[((size_t)v * 3 + c) * w + t] = (float)m->g0[(size_t)v * nt + t0 + t];
    if (!r) r = gpu_buffer_upload(g->ctx, &b->f[0], 0, stage, (uint64_t)nv * 3 * w * sizeof(float));
    if (r) return r;
    const uint64_t field = (uint64_t)nv * 3 * w * sizeof(float);
    uint32_t slice = (nv + PRT_HAAR_GATHER_SLICES - 1) / PRT_HAAR_GATHER_SLICES;
    if (slice > MAX_GROUPS_Y) slice = MAX_GROUPS_Y;
    if (!slice) slice = 1;
    for (int k = 1; !r && k <= bounces; k++) {
        gpu_descriptor d[6] = {
            {.binding = PRT_HAAR_GATHER_BIND_START, .buffer = &b->start}, {.binding = PRT_HAAR_GATHER_BIND_U, .buffer = &b->u},
            {.binding = PRT_HAAR_GATHER_BIND_W, .buffer = &b->w},
            {.binding = PRT_HAAR_GATHER_BIND_G0, .buffer = &b->g0, .range = (uint64_t)nv * w * sizeof(float)},
            {.binding = PRT_HAAR_GATHER_BIND_PREV, .buffer = &b->f[(k - 1) & 1], .range = field},
            {.binding = PRT_HAAR_GATHER_BIND_CUR, .buffer = &b->f[k & 1], .range = field}};
        for (uint32_t first = 0; !r && first < nv; first += slice) {
            const uint32_t count = nv - first < slice ? nv - first : slice;
            VkCommandBuffer cmd = gpu_cmd_begin(g->ctx, "prt_haar.bounce_gather");
            gpu_label_begin(g->ctx, cmd, "prt_haar.bounce_gather");
            gpu_bind(g->ctx, cmd, &g->gather, d, 6);
            prt_haar_bake_push push = {.first_vertex = first, .texels = w};
            gpu_push_constants(cmd, &g->gather, &push, sizeof push);
            vkCmdDispatch(cmd, gpu_groups(w, PRT_HAAR_BAKE_LOCAL), count, 1);
            // The next bounce reads this one's field and overwrites the field this one read; the readback copies the last.
            gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT | VK_ACCESS_2_SHADER_STORAGE_READ_BIT,
                               VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_2_COPY_BIT | VK_PIPELINE_STAGE_2_HOST_BIT,
                               VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT | VK_ACCESS_2_TRANSFER_READ_BIT |
                                   VK_ACCESS_2_HOST_READ_BIT);
            gpu_label_end(g->ctx, cmd);
            double ts = time_now_s();
            r = gpu_cmd_submit_wait(g->ctx, cmd, NULL);
            g->st.gather_gpu_s += time_now_s() - ts;
            // Work done: the earlier chunks' B passes of t0 texels, this chunk's k - 1 passes and the slices of pass k
            // (a vertex's cost taken as equal: its entries differ, the slices average them).
            const double done = (double)t0 * bounces + (double)w * (k - 1 + (double)(first + count) / nv);
            if (!r) prt_haar_step_update(step, done / ((double)m->texel_count * bounces));
        }
    }
    return r ? r : gpu_buffer_readback(g->ctx, &b->f[bounces & 1], 0, stage, field);
}

// g_B of every texel (prt_haar_bounce_hooks.gather), chunk by chunk.
static bn_result gather_hook(void *user, const prt_haar_gather_matrix *m, int bounces, float *out, prt_haar_step *step)
{
    bounce_gpu *g = user;
    const uint32_t nv = m->vertex_count, nt = m->texel_count;
    const uint64_t entries = m->start[nv];
    if (entries >= UINT32_MAX) {
        log_error("prt haar bake: %llu gather entries: the GPU bounce addresses fewer than 2^32 (use --bake-on cpu)",
                  (unsigned long long)entries);
        return BN_EINPUT;
    }
    uint32_t w = chunk_texels(g->ctx, nv, nt);
    if (g->force_chunk && g->force_chunk < w) w = g->force_chunk;
    g->st.chunk_texels = w;
    uint32_t *start = bn_try_alloc((size_t)nv + 1, sizeof *start, "Haar bounce gather");
    float *stage = bn_try_alloc((size_t)nv * 3 * w, sizeof *stage, "Haar bounce chunk");
    gather_buffers b = {0};
    bn_result r = start && stage ? BN_OK : BN_EFAIL;
    for (uint32_t v = 0; !r && v <= nv; v++) start[v] = (uint32_t)m->start[v];
    if (!r) r = storage(g->ctx, "prt_haar.gather_start", ((uint64_t)nv + 1) * 4, start, &b.start);
    if (!r) r = storage(g->ctx, "prt_haar.gather_u", entries * 4, entries ? m->u : NULL, &b.u);
    if (!r) r = storage(g->ctx, "prt_haar.gather_w", entries * 12, entries ? m->w : NULL, &b.w);
    if (!r) r = storage(g->ctx, "prt_haar.gather_g0", (uint64_t)nv * w * 4, NULL, &b.g0);
    if (!r) r = storage(g->ctx, "prt_haar.gather_field0", (uint64_t)nv * 3 * w * 4, NULL, &b.f[0]);
    if (!r) r = storage(g->ctx, "prt_haar.gather_field1", (uint64_t)nv * 3 * w * 4, NULL, &b.f[1]);
    for (uint32_t t0 = 0; !r && t0 < nt; t0 += w) {
        const uint32_t cw = nt - t0 < w ? nt - t0 : w;
        if ((r = gather_chunk(g, &b, m, bounces, t0, cw, stage, step))) break;
        g->st.chunks++;
        for (uint32_t v = 0; v < nv; v++)
            for (int c = 0; c < 3; c++)
                memcpy(out + ((size_t)v * 3 + c) * nt + t0, stage + ((size_t)v * 3 + c) * cw, cw * sizeof(float));
    }
    gpu_buffer *all[] = {&b.start, &b.u, &b.w, &b.g0, &b.f[0], &b.f[1]};
    for (size_t i = 0; i < sizeof all / sizeof *all; i++) gpu_buffer_destroy(g->ctx, all[i]);
    free(start), free(stage);
    return r;
}

// The BVH, vertices and texel table on the device, the hit buffer of one batch, the two pipelines.
static bn_result setup(bounce_gpu *g, const prt_mesh *m, uint32_t cube_size, uint32_t force_batch, uint32_t *batch)
{
    uint64_t per = (uint64_t)g->texels * sizeof(rt_hit), range = g->ctx->props.limits.maxStorageBufferRange, n = PRT_HAAR_BATCH_BYTES / per;
    if (range / per < n) n = range / per;
    if (n > MAX_GROUPS_Y) n = MAX_GROUPS_Y;
    if (force_batch && force_batch < n) n = force_batch;
    *batch = g->st.trace_batch = n ? (uint32_t)n : 1;
    rt_bvh bvh;
    bn_result r = rt_bvh_init(&bvh, &(rt_bvh_desc){.name = "haar bounce bake (GPU)", .positions = m->positions,
                                                    .vertex_count = m->vertex_count, .indices = m->indices, .tri_count = m->index_count / 3});
    if (r) return r;
    prt_bake_vertex *verts = bn_try_alloc(m->vertex_count ? m->vertex_count : 1, sizeof *verts, "Haar bounce vertices");
    float *table = NULL;
    r = verts ? prt_haar_texel_table(cube_size, &table) : BN_EFAIL;
    for (uint32_t v = 0; !r && v < m->vertex_count; v++) {
        const float *p = m->positions + 3 * (size_t)v, *n = m->normals + 3 * (size_t)v;
        verts[v] = (prt_bake_vertex){{p[0], p[1], p[2], 0}, {n[0], n[1], n[2], 0}, {0, 0, 0, 0}};
    }
    if (!r) r = storage(g->ctx, "prt_haar.bounce_nodes", (uint64_t)bvh.node_count * sizeof(rt_node), bvh.nodes, &g->nodes);
    if (!r) r = storage(g->ctx, "prt_haar.bounce_tris", (uint64_t)bvh.tri_count * sizeof(rt_tri), bvh.tri_count ? bvh.tris : NULL, &g->tris);
    if (!r) r = storage(g->ctx, "prt_haar.bounce_vertices", (uint64_t)m->vertex_count * sizeof *verts, verts, &g->verts);
    if (!r) r = storage(g->ctx, "prt_haar.bounce_texels", (uint64_t)g->texels * 16, table, &g->table);
    if (!r) r = storage(g->ctx, "prt_haar.bounce_hits", (uint64_t)*batch * per, NULL, &g->hits);
    if (!r) r = pipeline(g->ctx, "prt_haar.bounce_rays", &shader_blobs[SHADER_prt_haar_hits_comp], 5, &g->trace);
    if (!r) r = pipeline(g->ctx, "prt_haar.bounce_gather", &shader_blobs[SHADER_prt_haar_gather_comp], 6, &g->gather);
    free(verts), free(table);
    rt_bvh_finish(&bvh);
    return r;
}

bn_result prt_haar_bounce_gpu_bake(gpu_context *ctx, prt_haar_data *d, const prt_haar_settings *s, const prt_haar_bounce_gpu_desc *desc,
                                   prt_haar_bounce_stats *stats, prt_haar_bounce_gpu_stats *gpu_stats)
{
    const prt_haar_bounce_gpu_desc dflt = {0};
    if (!desc) desc = &dflt;
    if (!ctx->shader_float64) {
        log_error("prt haar bake: the device %s has no shaderFloat64, which the watertight ray test needs (shaders/rt_ray.glsl; "
                  "--bake-on cpu bakes on the CPU)", ctx->props.deviceName);
        return BN_EFAIL;
    }
    bn_result r = prt_haar_settings_check(s, "prt haar bake");
    if (r) return r;
    bounce_gpu g = {.ctx = ctx, .texels = 6u * s->cube_size * s->cube_size, .force_chunk = desc->chunk_texels};
    uint32_t batch = 0;
    // The budget is checked (one line, nothing allocated) before anything goes to the device.
    if (prt_haar_bounce_bytes(d->mesh.vertex_count, s->cube_size) <= PRT_HAAR_BOUNCE_BUDGET_BYTES) r = setup(&g, &d->mesh, s->cube_size, desc->batch_vertices, &batch);
    // The transform's batch: fields of 6 R^2 floats within PRT_HAAR_BATCH_BYTES (at least one vertex's three channels).
    uint64_t fields = PRT_HAAR_BATCH_BYTES / (4ull * g.texels);
    fields = fields < 3 ? 3 : fields > 65535 ? 65535 : fields;
    if (!r && !(r = prt_haar_transform_pass_create(ctx, s->cube_size, (uint32_t)fields, 0, &g.transform))) g.have_transform = true;
    if (!r)
        r = prt_haar_bounce_bake_with(d, s, &(prt_haar_bounce_hooks){.trace = trace_hook, .batch = batch, .gather = gather_hook, .user = &g,
                                                                     .report = desc->report, .transform = transform_hook,
                                                                     .transform_batch = (uint32_t)fields}, stats);
    if (g.have_transform) prt_haar_transform_pass_destroy(ctx, &g.transform);
    gpu_pipeline_destroy(ctx, &g.trace);
    gpu_pipeline_destroy(ctx, &g.gather);
    gpu_buffer *all[] = {&g.nodes, &g.tris, &g.verts, &g.table, &g.hits};
    for (size_t i = 0; i < sizeof all / sizeof *all; i++) gpu_buffer_destroy(ctx, all[i]);
    if (gpu_stats) *gpu_stats = g.st;
    return r;
}
