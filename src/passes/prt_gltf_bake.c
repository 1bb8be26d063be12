// The glTF glossy bake on the GPU (prt_gltf_bake.h): uploads, one dispatch per batch of vertices, readback, finish.
#include "passes/prt_gltf_bake.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "shaders_gen.h"
#include "shared.h"

_Static_assert(PRT_BAKE_GLTF_MU == PRT_GLTF_MU && PRT_BAKE_GLTF_NKMAX == PRT_GLTF_MAX_NK, "glTF table layout");
_Static_assert(PRT_BAKE_BIND_GLTF_LOBES == PRT_BAKE_BIND_PREV + PRT_BAKE_CHUNKS, "glTF lobe binding after the chunks");
_Static_assert(PRT_BAKE_GLTF_PHI == PRT_GLTF_PHI && PRT_BAKE_GLTF_ASTEPS == PRT_GLTF_ANISO_STEPS, "glTF anisotropic table layout");
_Static_assert(PRT_BAKE_BIND_GLTF_ALOBES == PRT_BAKE_BIND_GLTF_LOBES + 1, "glTF anisotropic tables after the lobes");
_Static_assert(PRT_BAKE_GLTF_ASLOT_FLOATS >= PRT_GLTF_ATABLES && PRT_BAKE_GLTF_ASLOT_FLOATS % 4 == 0, "glTF anisotropic slot map");

#define BATCH 512u // vertices per submit: about 0.1 s on lavapipe at 1024 rays, far below any watchdog
#define LOBE_FLOATS ((size_t)4 * PRT_GLTF_MU * PRT_GLTF_MAX_NK)
#define ALOBE_FLOATS ((size_t)4 * PRT_GLTF_MU * PRT_GLTF_PHI * PRT_GLTF_MAX_NK)

typedef struct gltf_gpu {
    gpu_buffer nodes, tris, verts, indices, sh, lobes, alobes, out;
    gpu_pipeline pipe;
} gltf_gpu;

static bn_result make_buffer(gpu_context *ctx, const char *name, uint64_t size, gpu_buffer *out, const void *data)
{
    return gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = name, .size = size ? size : 16, .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
                                                     .data = size ? data : NULL}, out);
}

// The anisotropic tables as floats: the slot map first (PRT_BAKE_GLTF_ASLOT_FLOATS floats, the grid index's slot,
// exact as a float), then the tables some vertex needs, in slots.
static bn_result upload_aniso(gpu_context *ctx, prt_gltf_alobe *const *atab, gltf_gpu *g)
{
    size_t n = 0, head = PRT_BAKE_GLTF_ASLOT_FLOATS;
    for (int k = 0; k < PRT_GLTF_ATABLES; k++) n += atab[k] != NULL;
    float *af = bn_try_alloc(head + n * ALOBE_FLOATS, sizeof(float), "PRT glTF anisotropic tables");
    if (!af) return BN_EFAIL;
    memset(af, 0, sizeof(float) * head);
    n = 0;
    for (int k = 0; k < PRT_GLTF_ATABLES; k++)
        if (atab[k]) {
            const double *src = &atab[k]->g[0][0][0][0];
            af[k] = (float)n;
            for (size_t e = 0; e < ALOBE_FLOATS; e++) af[head + n * ALOBE_FLOATS + e] = (float)src[e];
            n++;
        }
    bn_result r = make_buffer(ctx, "prt_gltf.alobes", (head + n * ALOBE_FLOATS) * 4, &g->alobes, af);
    free(af);
    return r;
}

// Vertex records (metallic, roughness cell, weight in albedo_exponent; anisotropic: the strength cell and weight in
// position.w, psi in normal.w), the tables as floats, the BVH, the output.
static bn_result upload(gpu_context *ctx, const prt_mesh *m, const rt_bvh *bvh, const float *mat, const float *an, prt_gltf_lobe *const *lobes,
                        uint32_t nk, gltf_gpu *g)
{
    prt_bake_vertex *verts = bn_try_alloc(m->vertex_count, sizeof *verts, "PRT glTF bake vertices");
    float *lf = calloc((PRT_GLTF_ROUGH_STEPS + 1) * LOBE_FLOATS, sizeof(float));
    bn_result r = verts && lf ? BN_OK : BN_EFAIL;
    for (uint32_t v = 0; v < m->vertex_count && !r; v++) {
        const float *p = m->positions + 3 * (size_t)v, *n = m->normals + 3 * (size_t)v, *mt = mat + 5 * (size_t)v;
        double w;
        int k = prt_gltf_rough_cell(mt[4], &w);
        const float *av = an + PRT_GLTF_ANISO_FLOATS * (size_t)v;
        double ws = 0;
        int ks = av[0] > 0 ? prt_gltf_aniso_cell(av[0], &ws) : 0;
        float ua = av[0] > 0 ? (float)(ks + ws) : 0.0f;
        if (av[0] > 0 && !(ua > 0)) ua = 0x1p-20f; // strength > 0 so small that k_s + w_s rounds to 0: still anisotropic (k_s 0)
        verts[v] = (prt_bake_vertex){{p[0], p[1], p[2], ua}, {n[0], n[1], n[2], av[1]}, {mt[3], (float)k, (float)w, 0}};
    }
    for (int k = 0; k <= PRT_GLTF_ROUGH_STEPS && !r; k++)
        if (lobes[k])
            for (size_t c = 0; c < 4; c++)
                for (size_t i = 0; i < PRT_GLTF_MU; i++)
                    for (size_t q = 0; q < PRT_GLTF_MAX_NK; q++)
                        lf[k * LOBE_FLOATS + (c * PRT_GLTF_MU + i) * PRT_GLTF_MAX_NK + q] = (float)lobes[k]->g[c][i][q];
    float table[PRT_SH_TABLE_FLOATS];
    prt_sh_table_floats(table);
    if (!r) r = make_buffer(ctx, "prt_gltf.bvh_nodes", (uint64_t)bvh->node_count * sizeof(rt_node), &g->nodes, bvh->nodes);
    if (!r) r = make_buffer(ctx, "prt_gltf.bvh_tris", (uint64_t)(bvh->tri_count ? bvh->tri_count : 1) * sizeof(rt_tri), &g->tris,
                            bvh->tri_count ? bvh->tris : NULL);
    if (!r) r = make_buffer(ctx, "prt_gltf.vertices", (uint64_t)m->vertex_count * sizeof *verts, &g->verts, verts);
    if (!r) r = make_buffer(ctx, "prt_gltf.indices", (uint64_t)m->index_count * 4, &g->indices, m->indices);
    if (!r) r = make_buffer(ctx, "prt_gltf.sh_table", sizeof table, &g->sh, table);
    if (!r) r = make_buffer(ctx, "prt_gltf.lobes", (PRT_GLTF_ROUGH_STEPS + 1) * LOBE_FLOATS * 4, &g->lobes, lf);
    if (!r) r = make_buffer(ctx, "prt_gltf.sums", (uint64_t)m->vertex_count * 2 * nk * nk * 4, &g->out, NULL);
    free(verts), free(lf);
    return r;
}

static bn_result make_pipeline(gpu_context *ctx, const prt_settings *s, gpu_pipeline *p)
{
    gpu_binding b[20];
    uint32_t n = 0;
    for (uint32_t i = 0; i <= PRT_BAKE_BIND_OUT; i++) b[n++] = (gpu_binding){i, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER};
    for (uint32_t i = 0; i < PRT_BAKE_CHUNKS; i++) b[n++] = (gpu_binding){PRT_BAKE_BIND_PREV + i, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER};
    b[n++] = (gpu_binding){PRT_BAKE_BIND_GLTF_LOBES, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER};
    b[n++] = (gpu_binding){PRT_BAKE_BIND_GLTF_ALOBES, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER};
    uint32_t spec[4] = {(uint32_t)s->order, 1, PRT_BAKE_TRACE_ANY, PRT_BAKE_LOCAL};
    const shader_blob *cs = &shader_blobs[SHADER_prt_bake_gltf_comp];
    return gpu_compute_pipeline_create(ctx, &(gpu_compute_desc){.name = "prt.bake_gltf", .shader = {cs->name, cs->code, cs->size},
                                                                .bindings = b, .binding_count = n, .push_size = sizeof(prt_bake_push),
                                                                .spec = spec, .spec_count = 4}, p);
}

// The bake's bindings (make_pipeline's), the sums' binding at [offset, offset + range).
#define GLTF_DESCRIPTORS (PRT_BAKE_BIND_OUT + 1 + PRT_BAKE_CHUNKS + 2)
static uint32_t descriptors(const gltf_gpu *g, uint64_t offset, uint64_t range, gpu_descriptor d[GLTF_DESCRIPTORS])
{
    uint32_t n = 0;
    d[n++] = (gpu_descriptor){.binding = PRT_BAKE_BIND_NODES, .buffer = &g->nodes};
    d[n++] = (gpu_descriptor){.binding = PRT_BAKE_BIND_TRIS, .buffer = &g->tris};
    d[n++] = (gpu_descriptor){.binding = PRT_BAKE_BIND_VERTICES, .buffer = &g->verts};
    d[n++] = (gpu_descriptor){.binding = PRT_BAKE_BIND_INDICES, .buffer = &g->indices};
    d[n++] = (gpu_descriptor){.binding = PRT_BAKE_BIND_SH, .buffer = &g->sh};
    d[n++] = (gpu_descriptor){.binding = PRT_BAKE_BIND_OUT, .buffer = &g->out, .offset = offset, .range = range};
    for (uint32_t c = 0; c < PRT_BAKE_CHUNKS; c++) d[n++] = (gpu_descriptor){.binding = PRT_BAKE_BIND_PREV + c, .buffer = &g->sh}; // unused
    d[n++] = (gpu_descriptor){.binding = PRT_BAKE_BIND_GLTF_LOBES, .buffer = &g->lobes};
    d[n++] = (gpu_descriptor){.binding = PRT_BAKE_BIND_GLTF_ALOBES, .buffer = &g->alobes};
    BN_CHECK(n <= GLTF_DESCRIPTORS);
    return n;
}

// Every vertex in batches of BATCH (binding offsets: BATCH x 2 L^4 x 4 bytes, a multiple of 256).
static bn_result dispatch_all(gpu_context *ctx, const gltf_gpu *g, const prt_settings *s, uint32_t vertex_count, uint32_t nk)
{
    uint32_t sx, sy;
    prt_strata(s->rays, &sx, &sy);
    prt_bake_push push = {.rays = s->rays, .sx = sx, .sy = sy, .seed = (uint32_t)s->seed ^ (uint32_t)(s->seed >> 32), .chunk_vertices = 1};
    uint64_t per_v = 2ull * nk * nk * 4;
    for (uint32_t first = 0; first < vertex_count; first += BATCH) {
        uint32_t count = vertex_count - first < BATCH ? vertex_count - first : BATCH;
        gpu_descriptor d[GLTF_DESCRIPTORS];
        uint32_t n = descriptors(g, first * per_v, count * per_v, d);
        push.first_vertex = first;
        VkCommandBuffer cmd = gpu_cmd_begin(ctx, "prt.bake_gltf");
        gpu_label_begin(ctx, cmd, "prt.bake_gltf");
        gpu_bind(ctx, cmd, &g->pipe, d, n);
        gpu_push_constants(cmd, &g->pipe, &push, sizeof push);
        vkCmdDispatch(cmd, count, 1, 1);
        // The readback copies what this wrote.
        gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                           VK_PIPELINE_STAGE_2_COPY_BIT | VK_PIPELINE_STAGE_2_HOST_BIT, VK_ACCESS_2_TRANSFER_READ_BIT | VK_ACCESS_2_HOST_READ_BIT);
        gpu_label_end(ctx, cmd);
        bn_result r = gpu_cmd_submit_wait(ctx, cmd, NULL);
        if (r) return r;
    }
    return BN_OK;
}

// The float sums to the world-frame matrices (prt_gltf_vertex_finish); false on a non-finite value.
static bool finish_all(const prt_mesh *m, const prt_settings *s, const float *mat, const float *sums, float *glossy)
{
    int nk = s->order * s->order;
    size_t nm = (size_t)nk * nk, ng = prt_glossy_floats(s->order, 3);
    double *ap = malloc(sizeof(double) * 2 * nm), *acc = malloc(sizeof(double) * ng);
    BN_CHECK(ap && acc);
    bool finite = true;
    for (uint32_t v = 0; v < m->vertex_count; v++) {
        const float *sv = sums + (size_t)v * 2 * nm;
        for (size_t e = 0; e < 2 * nm; e++) ap[e] = sv[e], finite &= isfinite(sv[e]) != 0;
        const float *nf = m->normals + 3 * (size_t)v;
        double n[3] = {nf[0], nf[1], nf[2]};
        prt_gltf_vertex_finish(n, mat + 5 * (size_t)v, s->rays, s->order, ap, ap + nm, acc);
        for (size_t e = 0; e < ng; e++) glossy[(size_t)v * ng + e] = (float)acc[e];
    }
    free(ap), free(acc);
    return finite;
}

static bn_result check_device(gpu_context *ctx, const prt_mesh *m, const prt_settings *s)
{
    uint64_t nk = (uint64_t)s->order * s->order, sums = (uint64_t)m->vertex_count * 2 * nk * nk * 4;
    if (!ctx->shader_float64) {
        log_error("prt: the glTF glossy GPU bake: the device %s has no shaderFloat64 (the watertight ray test needs it)", ctx->props.deviceName);
        return BN_EFAIL;
    }
    if (sums > ctx->max_allocation || (uint64_t)m->vertex_count * sizeof(prt_bake_vertex) > ctx->props.limits.maxStorageBufferRange ||
        (uint64_t)BATCH * 2 * nk * nk * 4 > ctx->props.limits.maxStorageBufferRange) {
        log_error("prt: the glTF glossy GPU bake needs %.1f MiB for the sums of %u vertices at order %d, more than the device %s allows; "
                  "--bake-on cpu bakes it on the host", sums / 1048576.0, m->vertex_count, s->order, ctx->props.deviceName);
        return BN_EINPUT;
    }
    return BN_OK;
}

bn_result prt_gltf_gpu_bake(gpu_context *ctx, const scene *sc, prt_mesh *m, const prt_settings *s, uint32_t threads, prt_data *out)
{
    if (!prt_gltf_settings_ok(s)) return BN_EINPUT;
    bn_result r = check_device(ctx, m, s);
    if (r) return r;
    double t0 = time_now_s();
    uint32_t nk = (uint32_t)(s->order * s->order);
    size_t nv = m->vertex_count ? m->vertex_count : 1;
    float *mat = malloc(sizeof(float) * 5 * nv), *an = malloc(sizeof(float) * PRT_GLTF_ANISO_FLOATS * nv);
    prt_gltf_lobe *lobes[PRT_GLTF_ROUGH_STEPS + 1] = {0};
    prt_gltf_alobe *atab[PRT_GLTF_ATABLES] = {0};
    rt_bvh bvh = {0};
    gltf_gpu g = {0};
    float *sums = NULL;
    int tables = 0, atables = 0;
    r = mat && an ? prt_gltf_vertex_materials(sc, m, mat) : BN_EFAIL;
    if (!r) r = prt_gltf_vertex_aniso(sc, m, an);
    if (!r) r = prt_gltf_tables(mat, m->vertex_count, s->order, threads, lobes, &tables);
    if (!r) r = prt_gltf_atables(mat, an, m->vertex_count, s->order, threads, lobes, atab, &atables);
    if (!r) r = rt_bvh_init(&bvh, &(rt_bvh_desc){.name = "prt gltf gpu bake", .positions = m->positions, .vertex_count = m->vertex_count,
                                                 .indices = m->indices, .tri_count = m->index_count / 3});
    if (!r) r = upload(ctx, m, &bvh, mat, an, lobes, nk, &g);
    if (!r) r = upload_aniso(ctx, atab, &g);
    if (!r) r = make_pipeline(ctx, s, &g.pipe);
    if (!r) r = dispatch_all(ctx, &g, s, m->vertex_count, nk);
    if (!r && !(sums = bn_try_alloc((size_t)m->vertex_count * 2 * nk * nk, sizeof(float), "PRT glTF bake sums"))) r = BN_EFAIL;
    if (!r) r = gpu_buffer_readback(ctx, &g.out, 0, sums, (uint64_t)m->vertex_count * 2 * nk * nk * 4);
    if (!r) {
        *out = (prt_data){.settings = *s, .scene_hash = sc->content_hash, .mesh = *m, .channels = 3};
        out->settings.brdf_key = prt_gltf_brdf_key(s->order, mat, an, m->vertex_count);
        memset(m, 0, sizeof *m);
        if (!(r = prt_data_alloc(out)) && !finish_all(&out->mesh, s, mat, sums, out->glossy)) {
            log_error("prt: the glTF glossy GPU bake returned non-finite values (device %s)", ctx->props.deviceName);
            r = BN_EFAIL;
        }
        out->bake_s = time_now_s() - t0;
        snprintf(out->device, sizeof out->device, "GPU: %.100s (prt_bake_gltf.comp)", ctx->props.deviceName);
        if (r) prt_data_free(out);
    }
    gpu_pipeline_destroy(ctx, &g.pipe);
    gpu_buffer *b[] = {&g.nodes, &g.tris, &g.verts, &g.indices, &g.sh, &g.lobes, &g.alobes, &g.out};
    for (size_t i = 0; i < sizeof b / sizeof *b; i++) gpu_buffer_destroy(ctx, b[i]);
    rt_bvh_finish(&bvh);
    prt_gltf_tables_free(lobes);
    prt_gltf_atables_free(atab);
    free(mat), free(an), free(sums);
    return r;
}

bn_result prt_gltf_bake_on(gpu_context *ctx, const scene *sc, prt_mesh *m, const prt_settings *s, prt_bake_path want, uint32_t threads,
                           prt_data *out)
{
    prt_bake_path path = prt_bake_path_resolve(ctx, want);
    bn_result r = path == PRT_BAKE_GPU ? prt_gltf_gpu_bake(ctx, sc, m, s, threads, out) : prt_gltf_bake(sc, m, s, threads, out);
    if (!r)
        log_verbose("prt: glTF glossy bake on the %s (%s; Vulkan device %s), %.3f s", path == PRT_BAKE_GPU ? "GPU" : "CPU",
                    want == PRT_BAKE_AUTO ? "auto: the CPU where the Vulkan device is the CPU" : "asked", ctx->props.deviceName, out->bake_s);
    return r;
}

// ---- the kernel on its own (prt_gltf_bake.h prt_gltf_kernel: the benchmark's roofline) -------------------------

#define X_NAME(id, name) name,
static const char *const gltf_kernel_scope_names[PRT_GLTF_KERNEL_SCOPE_COUNT] = {PRT_GLTF_KERNEL_SCOPES(X_NAME)};
#undef X_NAME

struct prt_gltf_kernel_gpu {
    gltf_gpu g;
};

bn_result prt_gltf_kernel_create(gpu_context *ctx, const scene *sc, const prt_mesh *m, const prt_settings *s, uint32_t threads,
                                 prt_gltf_kernel *out)
{
    memset(out, 0, sizeof *out);
    if (!prt_gltf_settings_ok(s)) return BN_EINPUT;
    bn_result r = check_device(ctx, m, s);
    if (r) return r;
    out->gpu = bn_xcalloc(1, sizeof *out->gpu);
    out->nk = (uint32_t)(s->order * s->order);
    size_t nv = m->vertex_count ? m->vertex_count : 1;
    float *mat = bn_xcalloc(5 * nv, sizeof *mat), *an = bn_xcalloc(PRT_GLTF_ANISO_FLOATS * nv, sizeof *an);
    prt_gltf_lobe *lobes[PRT_GLTF_ROUGH_STEPS + 1] = {0};
    prt_gltf_alobe *atab[PRT_GLTF_ATABLES] = {0};
    int tables = 0, atables = 0;
    rt_bvh bvh = {0};
    r = prt_gltf_vertex_materials(sc, m, mat);
    if (!r) r = prt_gltf_vertex_aniso(sc, m, an); // as prt_gltf_gpu_bake: the same inputs, the same tables
    if (!r) r = prt_gltf_tables(mat, m->vertex_count, s->order, threads, lobes, &tables);
    if (!r) r = prt_gltf_atables(mat, an, m->vertex_count, s->order, threads, lobes, atab, &atables);
    if (!r) r = rt_bvh_init(&bvh, &(rt_bvh_desc){.name = "prt gltf kernel", .positions = m->positions, .vertex_count = m->vertex_count,
                                                 .indices = m->indices, .tri_count = m->index_count / 3});
    if (!r) out->node_count = bvh.node_count, out->tri_count = bvh.tri_count, out->tables = (uint32_t)tables;
    if (!r) r = upload(ctx, m, &bvh, mat, an, lobes, out->nk, &out->gpu->g);
    if (!r) r = upload_aniso(ctx, atab, &out->gpu->g);
    if (!r) r = make_pipeline(ctx, s, &out->gpu->g.pipe);
    if (!r) r = gpu_timer_create(ctx, &(gpu_timer_desc){.name = "prt_gltf.kernel", .scope_names = gltf_kernel_scope_names,
                                                        .scope_count = PRT_GLTF_KERNEL_SCOPE_COUNT}, &out->timer);
    uint32_t sx, sy;
    prt_strata(s->rays, &sx, &sy);
    out->push = (prt_bake_push){.rays = s->rays, .sx = sx, .sy = sy, .seed = (uint32_t)s->seed ^ (uint32_t)(s->seed >> 32), .chunk_vertices = 1};
    rt_bvh_finish(&bvh);
    prt_gltf_tables_free(lobes);
    prt_gltf_atables_free(atab);
    free(mat), free(an);
    if (r) prt_gltf_kernel_destroy(ctx, out);
    return r;
}

// dispatch_all's bindings and dispatch for vertices [0, count), inside the timer's scope.
void prt_gltf_kernel_record(gpu_context *ctx, VkCommandBuffer cmd, prt_gltf_kernel *k, uint32_t count)
{
    BN_CHECK(count > 0 && count <= BATCH);
    const gltf_gpu *g = &k->gpu->g;
    const uint64_t per_v = 2ull * k->nk * k->nk * 4;
    gpu_descriptor d[GLTF_DESCRIPTORS];
    uint32_t n = descriptors(g, 0, count * per_v, d);
    k->push.first_vertex = 0;
    gpu_timer_frame_begin(ctx, &k->timer, cmd);
    gpu_timer_begin(ctx, &k->timer, cmd, PRT_GLTF_KERNEL_DISPATCH);
    // The previous run wrote the same sums; both barriers inside the scope (lavapipe's timestamps: prt_bake_kernel_record).
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                       VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
    gpu_bind(ctx, cmd, &g->pipe, d, n);
    gpu_push_constants(cmd, &g->pipe, &k->push, sizeof k->push);
    vkCmdDispatch(cmd, count, 1, 1);
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                       VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_2_COPY_BIT | VK_PIPELINE_STAGE_2_HOST_BIT,
                       VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT | VK_ACCESS_2_TRANSFER_READ_BIT | VK_ACCESS_2_HOST_READ_BIT);
    gpu_timer_end(ctx, &k->timer, cmd, PRT_GLTF_KERNEL_DISPATCH);
}

bn_result prt_gltf_kernel_read(gpu_context *ctx, const prt_gltf_kernel *k, uint32_t count, float *sums)
{
    return gpu_buffer_readback(ctx, &k->gpu->g.out, 0, sums, (uint64_t)count * 2 * k->nk * k->nk * 4);
}

void prt_gltf_kernel_destroy(gpu_context *ctx, prt_gltf_kernel *k)
{
    if (k->gpu) {
        gltf_gpu *g = &k->gpu->g;
        gpu_pipeline_destroy(ctx, &g->pipe);
        gpu_buffer *b[] = {&g->nodes, &g->tris, &g->verts, &g->indices, &g->sh, &g->lobes, &g->alobes, &g->out};
        for (size_t i = 0; i < sizeof b / sizeof *b; i++) gpu_buffer_destroy(ctx, b[i]);
    }
    free(k->gpu);
    gpu_timer_destroy(ctx, &k->timer);
    memset(k, 0, sizeof *k);
}
