#include "passes/prt_haar_bake.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "basis/basis.h"
#include "core/util.h"
#include "passes/prt_haar_bounce_gpu.h"
#include "passes/prt_haar_transform.h"
#include "rt/bvh.h"
#include "shaders_gen.h"
#include "shared.h"

#define MAX_GROUPS_Y 65535u // maxComputeWorkGroupCount[1] every Vulkan device has

typedef struct haar_gpu {
    gpu_buffer nodes, tris, verts, texels, out;
} haar_gpu;

static void haar_gpu_destroy(gpu_context *ctx, haar_gpu *g)
{
    gpu_buffer *b[] = {&g->nodes, &g->tris, &g->verts, &g->texels, &g->out};
    for (size_t i = 0; i < sizeof b / sizeof *b; i++) gpu_buffer_destroy(ctx, b[i]);
}

static bn_result make_buffer(gpu_context *ctx, const char *name, uint64_t size, gpu_buffer *out, const void *data)
{
    return gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = name, .size = size ? size : 16, .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
                                                     .data = size ? data : NULL}, out);
}

// Vertices per batch: the output within PRT_HAAR_BATCH_BYTES and one storage-buffer range, the groups within y's limit.
static uint32_t batch_size(const gpu_context *ctx, uint32_t texels, const prt_haar_bake_desc *desc)
{
    uint64_t row = (uint64_t)texels * 4, range = ctx->props.limits.maxStorageBufferRange;
    uint64_t n = PRT_HAAR_BATCH_BYTES / row;
    if (range / row < n) n = range / row;
    if (n > MAX_GROUPS_Y) n = MAX_GROUPS_Y;
    if (desc->batch_vertices && desc->batch_vertices < n) n = desc->batch_vertices;
    return n ? (uint32_t)n : 1;
}

static bn_result upload(gpu_context *ctx, const prt_mesh *m, const rt_bvh *bvh, const float *table, uint32_t texels, uint32_t batch,
                        haar_gpu *g)
{
    prt_bake_vertex *verts = bn_try_alloc(m->vertex_count ? m->vertex_count : 1, sizeof *verts, "Haar bake vertices");
    if (!verts) return BN_EFAIL;
    for (uint32_t v = 0; v < m->vertex_count; v++) {
        const float *p = m->positions + 3 * (size_t)v, *n = m->normals + 3 * (size_t)v;
        verts[v] = (prt_bake_vertex){{p[0], p[1], p[2], 0}, {n[0], n[1], n[2], 0}, {0, 0, 0, 0}};
    }
    bn_result r = make_buffer(ctx, "prt_haar.bvh_nodes", (uint64_t)bvh->node_count * sizeof(rt_node), &g->nodes, bvh->nodes);
    if (!r) r = make_buffer(ctx, "prt_haar.bvh_tris", (uint64_t)(bvh->tri_count ? bvh->tri_count : 1) * sizeof(rt_tri), &g->tris,
                            bvh->tri_count ? bvh->tris : NULL);
    if (!r) r = make_buffer(ctx, "prt_haar.vertices", (uint64_t)m->vertex_count * sizeof *verts, &g->verts, verts);
    if (!r) r = make_buffer(ctx, "prt_haar.texels", (uint64_t)texels * 16, &g->texels, table);
    if (!r) r = make_buffer(ctx, "prt_haar.transport", (uint64_t)batch * texels * 4, &g->out, NULL);
    free(verts);
    return r;
}

static bn_result make_pipeline(gpu_context *ctx, prt_transport transport, gpu_pipeline *p)
{
    gpu_binding b[5];
    for (uint32_t i = 0; i < 5; i++) b[i] = (gpu_binding){i, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER};
    uint32_t spec[1] = {transport == PRT_SHADOWED ? PRT_BAKE_TRACE_ANY : PRT_BAKE_TRACE_NONE};
    const shader_blob *cs = &shader_blobs[SHADER_prt_haar_bake_comp];
    return gpu_compute_pipeline_create(ctx, &(gpu_compute_desc){.name = "prt_haar.bake", .shader = {cs->name, cs->code, cs->size},
                                                                .bindings = b, .binding_count = 5,
                                                                .push_size = sizeof(prt_haar_bake_push), .spec = spec, .spec_count = 1},
                                       p);
}

// One batch: vertices [first, first + count) traced into g->out, then (tp not NULL) Haar-transformed on the GPU in a
// submit of its own (timed apart), and read back into field (count x texels floats: the coefficients, or the field).
static bn_result trace_batch(gpu_context *ctx, const haar_gpu *g, const gpu_pipeline *p, prt_haar_transform_pass *tp, uint32_t texels,
                             uint32_t first, uint32_t count, float *field, prt_haar_bake_stats *st)
{
    gpu_descriptor d[5] = {
        {.binding = PRT_HAAR_BIND_NODES, .buffer = &g->nodes},   {.binding = PRT_HAAR_BIND_TRIS, .buffer = &g->tris},
        {.binding = PRT_HAAR_BIND_VERTICES, .buffer = &g->verts}, {.binding = PRT_HAAR_BIND_TEXELS, .buffer = &g->texels},
        {.binding = PRT_HAAR_BIND_OUT, .buffer = &g->out, .range = (uint64_t)count * texels * 4}};
    prt_haar_bake_push push = {.first_vertex = first, .texels = texels};
    VkCommandBuffer cmd = gpu_cmd_begin(ctx, "prt_haar.bake");
    gpu_label_begin(ctx, cmd, "prt_haar.bake");
    gpu_bind(ctx, cmd, p, d, 5);
    gpu_push_constants(cmd, p, &push, sizeof push);
    vkCmdDispatch(cmd, (texels + PRT_HAAR_BAKE_LOCAL - 1) / PRT_HAAR_BAKE_LOCAL, count, 1);
    // The readback copies what the dispatch wrote.
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                       VK_PIPELINE_STAGE_2_COPY_BIT | VK_PIPELINE_STAGE_2_HOST_BIT, VK_ACCESS_2_TRANSFER_READ_BIT | VK_ACCESS_2_HOST_READ_BIT);
    gpu_label_end(ctx, cmd);
    double t0 = time_now_s();
    bn_result r = gpu_cmd_submit_wait(ctx, cmd, NULL);
    st->trace_s += time_now_s() - t0;
    st->dispatches++;
    if (r) return r;
    if (tp) {
        cmd = gpu_cmd_begin(ctx, "prt_haar.transform");
        prt_haar_transform_record(ctx, cmd, tp, &g->out, count);
        t0 = time_now_s();
        r = gpu_cmd_submit_wait(ctx, cmd, NULL);
        st->transform_s += time_now_s() - t0;
        if (r) return r;
    }
    return gpu_buffer_readback(ctx, tp ? &tp->coeffs : &g->out, 0, field, (uint64_t)count * texels * 4);
}

// Rows of one batch from its read-back fields (coeffs: the GPU's coefficients; else the fields, transformed here in
// double, the C twin of the GPU transform, timed into transform_s); shadowed rays counted (one per texel with n.w_t > 0,
// as the shader).
static bn_result batch_rows(prt_haar_data *out, const prt_haar_bake_desc *desc, const basis *b, const float *table, const float *field,
                            bool coeffs, uint32_t first, uint32_t count, double *dfield, double *scratch, prt_haar_bake_stats *st)
{
    uint32_t texels = b->texel_count;
    for (uint32_t i = 0; i < count; i++) {
        uint32_t v = first + i;
        const float *n = out->mesh.normals + 3 * (size_t)v, *f = field + (size_t)i * texels;
        for (uint32_t t = 0; t < texels; t++) {
            if (!isfinite(f[t])) {
                log_error("prt haar bake: vertex %u %s %u: the device returned a non-finite value", v, coeffs ? "coefficient" : "texel", t);
                return BN_EFAIL;
            }
            dfield[t] = f[t];
            if (out->settings.transport == PRT_SHADOWED) {
                const float *e = table + 4 * (size_t)t;
                st->rays += n[0] * e[0] + n[1] * e[1] + n[2] * e[2] > 0.0f;
            }
        }
        if (desc->dense_sink) {
            desc->dense_sink(desc->sink_user, v, dfield);
            continue;
        }
        if (!coeffs) {
            double t0 = time_now_s();
            basis_project(b, BASIS_LIGHT, dfield, 1, scratch); // the field carries Omega_t already
            st->transform_s += time_now_s() - t0;
        }
        bn_result r = prt_haar_rows_add_coeffs(out, v, coeffs ? dfield : scratch);
        if (r) return r;
    }
    return BN_OK;
}

// Interreflected transport: the GPU bounce pass or its C twin, as desc->path resolves on this device.
static bn_result bounce_bake(gpu_context *ctx, const prt_haar_settings *s, const prt_haar_bake_desc *desc, prt_haar_data *out,
                             prt_haar_bake_stats *stats, double t_start)
{
    if (desc->dense_sink) {
        log_error("prt haar bake: dense transport rows are made for unshadowed and shadowed transport only");
        return BN_EINPUT;
    }
    prt_haar_bounce_stats bs = {0};
    prt_bake_path path = prt_bake_path_resolve(ctx, desc->path);
    const prt_haar_bounce_report report = {.quiet = desc->quiet, .on_progress = desc->on_progress, .user = desc->progress_user,
                                           .clock = desc->clock, .clock_user = desc->clock_user};
    bn_result r = path == PRT_BAKE_GPU
                      ? prt_haar_bounce_gpu_bake(ctx, out, s, &(prt_haar_bounce_gpu_desc){.report = report, .batch_vertices = desc->batch_vertices,
                                                                                         .chunk_texels = desc->chunk_texels}, &bs, NULL)
                      : prt_haar_bounce_bake(out, s, &report, &bs);
    if (stats) {
        *stats = (prt_haar_bake_stats){.trace_s = bs.trace_s, .rows_s = bs.gather_s + bs.rows_s, .rays = bs.rays,
                                       .total_s = time_now_s() - t_start, .gather_entries = bs.gather_entries, .path = path,
                                       .gather_s = bs.gather_s, .transform_s = bs.transform_s, .transform_on_gpu = path == PRT_BAKE_GPU};
    }
    if (!r) out->bake_s = time_now_s() - t_start;
    return r;
}

bn_result prt_haar_gpu_bake(gpu_context *ctx, const prt_haar_settings *s, const prt_haar_bake_desc *desc, prt_haar_data *out,
                            prt_haar_bake_stats *stats)
{
    prt_haar_bake_desc dflt = {0};
    if (!desc) desc = &dflt;
    prt_haar_bake_stats st = {.path = PRT_BAKE_GPU};
    double t_start = time_now_s();
    bn_result r = prt_haar_settings_check(s, "prt haar bake");
    if (r) return r;
    if (s->transport == PRT_INTERREFLECTED) return bounce_bake(ctx, s, desc, out, stats, t_start);
    if (!ctx->shader_float64) {
        log_error("prt haar bake: the device %s has no shaderFloat64, which the watertight ray test needs (shaders/rt_ray.glsl)",
                  ctx->props.deviceName);
        return BN_EFAIL;
    }
    out->settings = *s;
    const prt_mesh *m = &out->mesh;
    basis b;
    if ((r = basis_init(&b, &(basis_desc){.kind = BASIS_HAAR, .cube_size = s->cube_size, .what = "prt haar bake"}))) return r;
    uint32_t texels = b.texel_count, batch = st.batch_vertices = batch_size(ctx, texels, desc);
    float *table = NULL, *field = NULL;
    double *dfield = NULL, *scratch = NULL;
    haar_gpu g = {0};
    gpu_pipeline pipe = {0};
    prt_haar_transform_pass tp = {0};
    const bool gpu_transform = st.transform_on_gpu = !desc->dense_sink && prt_bake_path_resolve(ctx, desc->transform) == PRT_BAKE_GPU;
    rt_bvh bvh = {0};
    bool have_bvh = false;
    if ((r = prt_haar_texel_table(s->cube_size, &table)) || (r = prt_haar_rows_begin(out))) goto done;
    field = bn_try_alloc((size_t)batch * texels, sizeof *field, "prt haar bake readback");
    dfield = bn_try_alloc(texels, sizeof *dfield, "prt haar bake field");
    scratch = bn_try_alloc(texels, sizeof *scratch, "prt haar bake row");
    if (!field || !dfield || !scratch) {
        r = BN_EFAIL;
        goto done;
    }
    double t0 = time_now_s();
    if ((r = rt_bvh_init(&bvh, &(rt_bvh_desc){.name = "prt haar bake mesh", .positions = m->positions, .vertex_count = m->vertex_count,
                                               .indices = m->indices, .tri_count = m->index_count / 3})))
        goto done;
    have_bvh = true;
    st.bvh_s = time_now_s() - t0;
    if ((r = upload(ctx, m, &bvh, table, texels, batch, &g))) goto done;
    st.device_bytes = g.nodes.size + g.tris.size + g.verts.size + g.texels.size + g.out.size;
    t0 = time_now_s();
    if ((r = make_pipeline(ctx, s->transport, &pipe)) || (gpu_transform && (r = prt_haar_transform_pass_create(ctx, s->cube_size, batch, 0, &tp))))
        goto done;
    st.pipelines_s = time_now_s() - t0;
    if (gpu_transform) st.device_bytes += tp.coeffs.size + tp.avg[0].size + tp.avg[1].size;
    char what[160];
    snprintf(what, sizeof what, "prt haar bake %s R %u, %u vertices x %u directions", prt_transport_name(s->transport), s->cube_size,
             m->vertex_count, texels);
    progress prog;
    if (!desc->quiet) progress_begin(&prog, what, m->vertex_count);
    for (uint32_t first = 0; first < m->vertex_count && !r; first += batch) {
        uint32_t count = m->vertex_count - first < batch ? m->vertex_count - first : batch;
        r = trace_batch(ctx, &g, &pipe, gpu_transform ? &tp : NULL, texels, first, count, field, &st);
        double tr = time_now_s();
        if (!r) r = batch_rows(out, desc, &b, table, field, gpu_transform, first, count, dfield, scratch, &st);
        st.rows_s += time_now_s() - tr;
        if (!desc->quiet) progress_update(&prog, first + count);
    }
    if (!desc->quiet) progress_end(&prog);
done:
    gpu_pipeline_destroy(ctx, &pipe);
    if (gpu_transform) prt_haar_transform_pass_destroy(ctx, &tp);
    haar_gpu_destroy(ctx, &g);
    if (have_bvh) rt_bvh_finish(&bvh);
    free(table), free(field), free(dfield), free(scratch);
    basis_finish(&b);
    st.total_s = time_now_s() - t_start;
    if (!r) out->bake_s = st.total_s;
    if (stats) *stats = st;
    return r;
}

bn_result prt_haar_bake_scene(gpu_context *ctx, const scene *sc, const prt_haar_settings *s, const prt_haar_bake_desc *desc,
                              prt_haar_data *out, prt_haar_bake_stats *stats)
{
    memset(out, 0, sizeof *out);
    bn_result r = prt_haar_settings_check(s, "prt haar bake");
    if (r) return r;
    double t0 = time_now_s();
    prt_settings edge = {.max_edge_m = s->max_edge_m};
    if ((r = prt_mesh_build(sc, prt_settings_edge_m(&edge, sc), s->max_vertices, &out->mesh))) return r;
    double mesh_s = time_now_s() - t0;
    out->scene_hash = sc->content_hash;
    r = prt_haar_gpu_bake(ctx, s, desc, out, stats);
    if (stats) {
        stats->mesh_s = mesh_s;
        stats->total_s += mesh_s;
    }
    if (!r) out->bake_s += mesh_s;
    if (r) prt_haar_data_free(out);
    return r;
}
