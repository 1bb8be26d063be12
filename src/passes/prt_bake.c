#include "passes/prt_bake.h"
#include "passes/prt_adapt_bake.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "core/util.h"
#include "shaders_gen.h"
#include "shared.h"

_Static_assert(PRT_BAKE_TRACE_NONE == PRT_TRACE_NONE && PRT_BAKE_TRACE_ANY == PRT_TRACE_ANY &&
                   PRT_BAKE_TRACE_GATHER == PRT_TRACE_GATHER, "trace kinds");
_Static_assert(PRT_SH_TABLE_FLOATS == 210 && SH_MAX_ORDER == 10, "SH table layout");

#define MAX_BATCH 65535u  // maxComputeWorkGroupCount[0] every Vulkan device has

typedef struct bake_gpu {
    gpu_buffer nodes, tris, verts, indices, sh, t[2], glossy;
    uint32_t nd, nk;          // floats of one vertex's transport vector (nk per channel), of its glossy matrix row
    uint64_t chunk;           // vertices per binding of the previous pass's transport
} bake_gpu;

// The SH recurrence constants as the bake and render shaders read them (shared.h PRT_SH_A, PRT_SH_B, PRT_SH_NMM).
void prt_sh_table_floats(float *table)
{
    memset(table, 0, PRT_SH_TABLE_FLOATS * sizeof(float));
    const sh_recurrence_table *tab = sh_table();
    for (int l = 0; l < SH_MAX_ORDER; l++)
        for (int m = 0; m < SH_MAX_ORDER; m++) {
            table[PRT_SH_A + 10 * l + m] = tab->a_f[l][m];
            table[PRT_SH_B + 10 * l + m] = tab->b_f[l][m];
        }
    for (int m = 0; m < SH_MAX_ORDER; m++) table[PRT_SH_NMM + m] = tab->nmm_f[m];
}

static uint64_t device_heap(gpu_context *ctx)
{
    uint64_t best = 0;
    for (uint32_t i = 0; i < ctx->memory.memoryHeapCount; i++)
        if ((ctx->memory.memoryHeaps[i].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT) && ctx->memory.memoryHeaps[i].size > best)
            best = ctx->memory.memoryHeaps[i].size;
    return best;
}

uint64_t prt_bake_device_bytes(uint32_t vertex_count, uint32_t index_count, const prt_settings *s)
{
    uint64_t v = vertex_count, tris = index_count / 3;
    uint64_t nd = (uint64_t)s->order * s->order * prt_channels(s), nk = (uint64_t)s->order * s->order;
    uint64_t b = tris * (64 + 48) + v * sizeof(prt_bake_vertex) + (uint64_t)index_count * 4 + PRT_SH_TABLE_FLOATS * 4;
    b += v * nd * 4 * (s->bounces > 0 ? 2 : 1);
    if (s->transport == PRT_GLOSSY) b += v * nd * nk * 4;
    return b;
}

static void fmt_mib(uint64_t b, char *out, size_t cap)
{
    if (b >= (1ull << 30)) snprintf(out, cap, "%.2f GiB", b / 1073741824.0);
    else snprintf(out, cap, "%.1f MiB", b / 1048576.0);
}

// Everything that must hold before a bake starts; one line when it does not.
static bn_result check_fits(gpu_context *ctx, const prt_mesh *m, const prt_settings *s, uint64_t chunk_vertices)
{
    uint64_t v = m->vertex_count, nd = (uint64_t)s->order * s->order * prt_channels(s), nk = (uint64_t)s->order * s->order;
    uint64_t range = ctx->props.limits.maxStorageBufferRange, alloc = ctx->max_allocation, heap = device_heap(ctx);
    uint64_t need = prt_bake_device_bytes(m->vertex_count, m->index_count, s);
    uint64_t t_bytes = v * nd * 4, g_bytes = s->transport == PRT_GLOSSY ? v * nd * nk * 4 : 0;
    char a[32], b[32], c[32];
    const char *what = NULL;
    uint64_t size = 0, limit = 0;
    if (v * sizeof(prt_bake_vertex) > range) what = "the vertex buffer", size = v * sizeof(prt_bake_vertex), limit = range;
    else if ((uint64_t)m->index_count * 4 > range) what = "the index buffer", size = (uint64_t)m->index_count * 4, limit = range;
    else if (s->bounces > 0 && t_bytes > PRT_BAKE_CHUNKS * (chunk_vertices * nd * 4)) what = "the transport gathered between passes",
                                                                                       size = t_bytes, limit = PRT_BAKE_CHUNKS * chunk_vertices * nd * 4;
    else if (t_bytes > alloc) what = "the transport buffer", size = t_bytes, limit = alloc;
    else if (g_bytes > alloc) what = "the glossy transport buffer", size = g_bytes, limit = alloc;
    else if (nd * nk * 4 > range) what = "one vertex's glossy matrix", size = nd * nk * 4, limit = range;
    if (what) {
        fmt_mib(size, a, sizeof a);
        fmt_mib(limit, b, sizeof b);
        log_error("prt bake: %s would take %s, more than this device allows (%s): %u vertices at order %d, %u channels; use fewer "
                  "vertices (--max-vertices, --max-edge) or a lower order", what, a, b, m->vertex_count, s->order, prt_channels(s));
        return BN_EINPUT;
    }
    if (heap && need > heap / 10 * 9) {
        fmt_mib(need, a, sizeof a);
        fmt_mib(heap, b, sizeof b);
        fmt_mib(t_bytes + g_bytes, c, sizeof c);
        log_error("prt bake: needs %s of device memory (transport %s for %u vertices at order %d), the device has %s; use fewer "
                  "vertices (--max-vertices, --max-edge) or a lower order", a, c, m->vertex_count, s->order, b);
        return BN_EINPUT;
    }
    return BN_OK;
}

static void bake_gpu_destroy(gpu_context *ctx, bake_gpu *g)
{
    gpu_buffer *b[] = {&g->nodes, &g->tris, &g->verts, &g->indices, &g->sh, &g->t[0], &g->t[1], &g->glossy};
    for (size_t i = 0; i < sizeof b / sizeof *b; i++) gpu_buffer_destroy(ctx, b[i]);
}

static bn_result make_buffer(gpu_context *ctx, const char *name, uint64_t size, gpu_buffer *out, const void *data)
{
    return gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = name, .size = size ? size : 16, .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
                                                     .data = size ? data : NULL}, out);
}

typedef struct pass_desc {
    prt_trace trace;
    bool glossy;
    const gpu_buffer *prev;   // NULL for the direct pass
    gpu_buffer *out;
} pass_desc;

// The diffuse shader's workgroup is one subgroup (prt_bake.comp); its reduction needs subgroup arithmetic.
static bn_result subgroup_size(gpu_context *ctx, uint32_t *out)
{
    VkPhysicalDeviceSubgroupProperties sp = {.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES};
    VkPhysicalDeviceProperties2 p2 = {.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2, .pNext = &sp};
    vkGetPhysicalDeviceProperties2(ctx->physical, &p2);
    VkSubgroupFeatureFlags need = VK_SUBGROUP_FEATURE_BASIC_BIT | VK_SUBGROUP_FEATURE_ARITHMETIC_BIT;
    if (!(sp.supportedStages & VK_SHADER_STAGE_COMPUTE_BIT) || (sp.supportedOperations & need) != need) {
        log_error("prt bake: the device %s has no subgroup arithmetic in compute shaders", ctx->props.deviceName);
        return BN_EFAIL;
    }
    uint32_t n = sp.subgroupSize;
    *out = n < 1 ? 1 : n > 64 ? 64 : n;
    return BN_OK;
}

static bn_result make_pipeline(gpu_context *ctx, const prt_settings *s, uint32_t channels, prt_trace trace, bool glossy, uint32_t local,
                               gpu_pipeline *p)
{
    gpu_binding b[16];
    uint32_t n = 0;
    for (uint32_t i = 0; i <= PRT_BAKE_BIND_OUT; i++) b[n++] = (gpu_binding){i, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER};
    if (glossy) b[n++] = (gpu_binding){PRT_BAKE_BIND_OUT_GLOSSY, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER};
    for (uint32_t i = 0; i < PRT_BAKE_CHUNKS; i++) b[n++] = (gpu_binding){PRT_BAKE_BIND_PREV + i, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER};
    uint32_t spec[4] = {(uint32_t)s->order, channels, (uint32_t)trace, local};
    const shader_blob *cs = &shader_blobs[glossy ? SHADER_prt_bake_glossy_comp : SHADER_prt_bake_comp];
    return gpu_compute_pipeline_create(ctx, &(gpu_compute_desc){.name = glossy ? "prt.bake_glossy" : "prt.bake",
                                                                .shader = {cs->name, cs->code, cs->size}, .bindings = b, .binding_count = n,
                                                                .push_size = sizeof(prt_bake_push), .spec = spec, .spec_count = 4}, p);
}

// The inputs (BVH, vertex records, indices, the SH recurrence table) and the transport buffers, on the device.
// previous[i] (may be NULL): the initial contents of transport buffer i (a single gather pass of a shard).
// The bake's device buffers. Memory (docs/scale.md "Memory"): on a device whose memory is the host's (lavapipe)
// every buffer here is a second copy of a host array, so the host BVH goes as its parts are uploaded (the CPU-only
// copies first, the nodes and the triangles each once on the device), the BVH before the vertices, and the vertex
// array built for the upload is freed at once: the peak is the host mesh + the device's BVH, vertices, indices and
// transport, never two BVHs. The BVH is consumed: only its stats stay valid.
static bn_result bake_upload(gpu_context *ctx, const prt_mesh *m, const prt_settings *s, rt_bvh *bvh, const float *const previous[2],
                             bake_gpu *g)
{
    rt_bvh_release_cpu_copies(bvh);
    bn_result r = make_buffer(ctx, "prt.bvh_nodes", (uint64_t)bvh->node_count * sizeof(rt_node), &g->nodes, bvh->nodes);
    free(bvh->nodes);
    bvh->nodes = NULL;
    if (!r) r = make_buffer(ctx, "prt.bvh_tris", (uint64_t)(bvh->tri_count ? bvh->tri_count : 1) * sizeof(rt_tri), &g->tris,
                            bvh->tri_count ? bvh->tris : NULL);
    free(bvh->tris);
    bvh->tris = NULL;
    prt_bake_vertex *verts = r ? NULL : bn_try_alloc(m->vertex_count, sizeof *verts, "PRT bake vertices");
    if (!r && !verts) r = BN_EFAIL;
    for (uint32_t v = 0; !r && v < m->vertex_count; v++) {
        const float *p = m->positions + 3 * (size_t)v, *n = m->normals + 3 * (size_t)v, *a = m->albedo_exponent + 4 * (size_t)v;
        verts[v] = (prt_bake_vertex){{p[0], p[1], p[2], 0}, {n[0], n[1], n[2], 0}, {a[0], a[1], a[2], a[3]}};
    }
    if (!r) r = make_buffer(ctx, "prt.vertices", (uint64_t)m->vertex_count * sizeof *verts, &g->verts, verts);
    free(verts);
    float table[PRT_SH_TABLE_FLOATS];
    prt_sh_table_floats(table);
    uint64_t tbytes = (uint64_t)m->vertex_count * g->nd * 4, gbytes = tbytes * g->nk;
    if (!r) r = make_buffer(ctx, "prt.indices", (uint64_t)m->index_count * 4, &g->indices, m->indices);
    if (!r) r = make_buffer(ctx, "prt.sh_table", sizeof table, &g->sh, table);
    if (!r) r = make_buffer(ctx, "prt.transport_a", tbytes, &g->t[0], previous[0]);
    if (!r && s->bounces > 0) r = make_buffer(ctx, "prt.transport_b", tbytes, &g->t[1], previous[1]);
    if (!r && s->transport == PRT_GLOSSY) r = make_buffer(ctx, "prt.transport_glossy", gbytes, &g->glossy, NULL);
    return r;
}

// One dispatch's bindings: vertices [first_v, first_v + count) of the outputs, the previous pass's transport in
// chunks of one storage-buffer range each.
static uint32_t bake_descriptors(const bake_gpu *g, const pass_desc *pd, uint32_t first_v, uint32_t count, gpu_descriptor *d)
{
    uint32_t n = 0;
    uint64_t nd = g->nd, nk = g->nk;
    d[n++] = (gpu_descriptor){.binding = PRT_BAKE_BIND_NODES, .buffer = &g->nodes};
    d[n++] = (gpu_descriptor){.binding = PRT_BAKE_BIND_TRIS, .buffer = &g->tris};
    d[n++] = (gpu_descriptor){.binding = PRT_BAKE_BIND_VERTICES, .buffer = &g->verts};
    d[n++] = (gpu_descriptor){.binding = PRT_BAKE_BIND_INDICES, .buffer = &g->indices};
    d[n++] = (gpu_descriptor){.binding = PRT_BAKE_BIND_SH, .buffer = &g->sh};
    d[n++] = (gpu_descriptor){.binding = PRT_BAKE_BIND_OUT, .buffer = pd->out, .offset = first_v * nd * 4, .range = count * nd * 4};
    if (pd->glossy)
        d[n++] = (gpu_descriptor){.binding = PRT_BAKE_BIND_OUT_GLOSSY, .buffer = &g->glossy, .offset = first_v * nd * nk * 4,
                                  .range = count * nd * nk * 4};
    for (uint32_t c = 0; c < PRT_BAKE_CHUNKS; c++) {
        uint64_t off = c * g->chunk * nd * 4, len = g->chunk * nd * 4;
        if (!pd->prev || off >= pd->prev->size) {
            d[n++] = (gpu_descriptor){.binding = PRT_BAKE_BIND_PREV + c, .buffer = &g->sh}; // unused: any valid buffer
        } else {
            if (pd->prev->size - off < len) len = pd->prev->size - off;
            d[n++] = (gpu_descriptor){.binding = PRT_BAKE_BIND_PREV + c, .buffer = pd->prev, .offset = off, .range = len};
        }
    }
    return n;
}

// The progress line and the desc's hook, from the fraction of the bake's cost done.
typedef struct bake_progress {
    progress prog;
    const prt_bake_desc *desc;
} bake_progress;

static void bake_progress_cb(void *user, double fraction)
{
    bake_progress *b = user;
    if (!b->desc->quiet) progress_update_fraction(&b->prog, fraction);
    if (b->desc->on_progress) b->desc->on_progress(b->desc->progress_user, fraction);
}

// One pass over vertices [v0, v1), in batches sized so that a submission takes about PRT_BAKE_TARGET_SUBMIT_S.
// bp (may be NULL): progress, frac0 + frac_per_vertex * vertices done.
static bn_result bake_pass(gpu_context *ctx, const bake_gpu *g, const pass_desc *pd, const gpu_pipeline *p, prt_bake_push push,
                           uint32_t v0, uint32_t v1, uint64_t max_batch, const prt_bake_desc *desc, prt_bake_stats *st,
                           bake_progress *bp, double frac0, double frac_per_vertex)
{
    double vertex_s = 0; // measured seconds per vertex of this pass
    uint32_t batch = desc->batch_vertices ? desc->batch_vertices : 64, done = 0;
    // Binding offsets are first vertex x floats per vertex x 4 bytes: from a multiple of 64 vertices they are multiples
    // of 256 bytes, every device's minStorageBufferOffsetAlignment or more. A range that starts elsewhere (a shard's,
    // vertex_count x i / n) is baked from the multiple of 64 below it: each vertex's transport depends on that vertex
    // (and the previous pass) only, so the up to 63 vertices before the range get the values a whole bake gives them,
    // in outputs outside the range, which the callers do not read. Progress counts the range's own vertices.
    uint32_t lead = v0 % 64;
    v0 -= lead;
    // The range in 8 slices (starts at multiples of 64 vertices, as binding offsets need), batches taken from them in
    // turn (bit-reversed order), so that the vertices done at any moment are spread over the mesh: the ETA's
    // premise that the cost so far is the pass's average (docs/prt.md "ETA"). Results do not depend on the order.
    static const uint32_t turn[8] = {0, 4, 2, 6, 1, 5, 3, 7};
    uint32_t cur[8], end[8];
    for (uint32_t k = 0; k < 8; k++) {
        cur[k] = k ? (v0 + (uint32_t)((uint64_t)(v1 - v0) * k / 8)) / 64 * 64 : v0;
        if (cur[k] < v0) cur[k] = v0;
    }
    for (uint32_t k = 0; k < 8; k++) end[k] = k < 7 ? cur[k + 1] : v1;
    for (uint32_t visit = 0; done < v1 - v0; visit++) {
        uint32_t sl = turn[visit % 8], first_v = cur[sl];
        if (first_v >= end[sl]) continue;
        if (!desc->batch_vertices && vertex_s > 0) {
            double want = PRT_BAKE_TARGET_SUBMIT_S / vertex_s;
            batch = want > (double)max_batch ? (uint32_t)max_batch : want < 64 ? 64 : (uint32_t)want / 64 * 64;
        }
        if (batch > max_batch) batch = (uint32_t)max_batch;
        uint32_t count = end[sl] - first_v < batch ? end[sl] - first_v : batch;
        gpu_descriptor d[16];
        uint32_t n = bake_descriptors(g, pd, first_v, count, d);
        push.first_vertex = first_v;
        VkCommandBuffer cmd = gpu_cmd_begin(ctx, "prt.bake");
        gpu_label_begin(ctx, cmd, pd->glossy ? "prt.bake_glossy" : pd->trace == PRT_TRACE_GATHER ? "prt.bake_gather" : "prt.bake_direct");
        gpu_bind(ctx, cmd, p, d, n);
        gpu_push_constants(cmd, p, &push, sizeof push);
        vkCmdDispatch(cmd, count, 1, 1);
        // The next pass and the readback read what this wrote: later commands in submission order (later submits
        // included) see it after this barrier.
        gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                           VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_2_COPY_BIT | VK_PIPELINE_STAGE_2_HOST_BIT,
                           VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_TRANSFER_READ_BIT | VK_ACCESS_2_HOST_READ_BIT);
        gpu_label_end(ctx, cmd);
        double ms = 0;
        bn_result r = gpu_cmd_submit_wait(ctx, cmd, &ms);
        if (r) return r;
        if (count >= 16) vertex_s = 1e-3 * ms / count;
        st->dispatches++;
        cur[sl] += count, done += count;
        if (bp) bake_progress_cb(bp, frac0 + frac_per_vertex * (done > lead ? done - lead : 0));
    }
    return BN_OK;
}

// Every value the device returned is finite, or one line says how many are not.
static bn_result check_finite(const gpu_context *ctx, const prt_data *out, uint32_t nd, uint32_t nk)
{
    const float *vals[2] = {out->diffuse, out->glossy};
    size_t counts[2] = {(size_t)out->mesh.vertex_count * nd, out->glossy ? (size_t)out->mesh.vertex_count * nd * nk : 0};
    size_t bad = 0;
    for (int k = 0; k < 2; k++)
        for (size_t i = 0; i < counts[k]; i++) bad += !isfinite(vals[k][i]);
    if (bad) {
        log_error("prt bake: %zu non-finite transport values (device %s)", bad, ctx ? ctx->props.deviceName : PRT_CPU_DEVICE);
        return BN_EFAIL;
    }
    return BN_OK;
}

// The BVH's arrays fit one storage-buffer binding each.
static bn_result check_bvh(gpu_context *ctx, const rt_bvh *bvh, uint32_t tri_count)
{
    uint64_t range = ctx->props.limits.maxStorageBufferRange;
    uint64_t nb = (uint64_t)bvh->node_count * sizeof(rt_node), tb = (uint64_t)bvh->tri_count * sizeof(rt_tri);
    if (nb <= range && tb <= range) return BN_OK;
    char a[32], b[32];
    fmt_mib(nb > tb ? nb : tb, a, sizeof a);
    fmt_mib(range, b, sizeof b);
    log_error("prt bake: the BVH's %s would take %s, more than one storage buffer can hold on this device (%s): %u triangles",
              nb > range ? "nodes" : "triangles", a, b, tri_count);
    return BN_EINPUT;
}

// The vertices and passes a bake runs (prt_bake_desc: all of them, or a shard's range and pass).
typedef struct bake_plan {
    uint32_t v0, v1;           // vertex range
    int p0, p1;                // passes p0 .. p1
    const float *init[2];      // initial contents of t[0], t[1]
} bake_plan;

static bn_result bake_plan_make(const prt_mesh *m, const prt_settings *s, const prt_bake_desc *desc, bake_plan *pl)
{
    *pl = (bake_plan){.v0 = desc->range_first, .v1 = desc->range_end, .p0 = 0, .p1 = s->bounces};
    if (!pl->v0 && !pl->v1) pl->v1 = m->vertex_count;
    if (desc->single_pass) pl->p0 = pl->p1 = desc->pass;
    bool partial = pl->v0 > 0 || pl->v1 < m->vertex_count;
    if (pl->v0 > pl->v1 || pl->v1 > m->vertex_count || pl->p0 < 0 || pl->p1 > s->bounces || (partial && pl->p0 != pl->p1) ||
        (pl->p0 > 0 && !desc->previous)) {
        log_error("prt bake: vertices %u..%u, passes %d..%d of a %u-vertex bake with %d bounces cannot be baked on their own", pl->v0,
                  pl->v1, pl->p0, pl->p1, m->vertex_count, s->bounces);
        return BN_EINPUT;
    }
    if (pl->p0 > 0) pl->init[(pl->p0 - 1) % 2] = desc->previous;
    return BN_OK;
}

// The pilot's clock: on a CPU device (lavapipe) the device's work is this process's CPU time, which the other
// processes of a loaded machine do not inflate; on a GPU, wall time.
static double pilot_clock_s(const gpu_context *ctx)
{
    if (ctx->props.deviceType != VK_PHYSICAL_DEVICE_TYPE_CPU) return time_now_s();
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void prt_bake_pilot_fit(double blocks_s, uint32_t blocks, uint32_t block_vertices, double singles_s, uint32_t singles, double *fixed_s,
                        double *vertex_s)
{
    // blocks_s = blocks (a + block_vertices b), singles_s = singles (a + b): two equations, a and b. Noise can push
    // either below 0: b keeps at least 1 % of the blocks' mean per vertex (a pass is never free), a at least 0.
    double per_block = blocks_s / (blocks ? blocks : 1), per_single = singles_s / (singles ? singles : 1);
    double b = block_vertices > 1 ? (per_block - per_single) / (block_vertices - 1) : per_block;
    double floor_b = 0.01 * per_block / (block_vertices ? block_vertices : 1);
    if (!(b >= floor_b)) b = floor_b;
    double a = per_single - b;
    *fixed_s = a > 0 ? a : 0, *vertex_s = b;
}

double prt_bake_pass_model_s(double fixed_s, double vertex_s, uint32_t vertices, uint64_t max_batch)
{
    if (!vertices) return 0;
    double want = vertex_s > 0 ? PRT_BAKE_TARGET_SUBMIT_S / vertex_s : (double)max_batch;
    double batch = want > (double)max_batch ? (double)max_batch : want < 64 ? 64 : floor(want / 64) * 64;
    double slice = vertices / 8.0, submits = vertices <= 64 ? 1 : 1 + ceil((slice - 64 > 0 ? slice - 64 : 0) / batch) + 7 * ceil(slice / batch);
    return submits * fixed_s + vertices * vertex_s;
}

// The GPU twin of prt_bake_cpu.c's pilot: each kind of pass of the plan timed on 8 blocks of vertices spread over the
// range (1 % of it, at least 256 vertices in all: blocks of 32, so that the fit below is not all noise) and on
// 4 single vertices, after an untimed block, baked into the
// outputs that the real passes overwrite (timed by pilot_clock_s); the two give the submit's fixed cost and the cost
// per vertex (prt_bake_pilot_fit), and the pass's cost is what its own submits take (prt_bake_pass_model_s).
// frac0[i] and per_vertex[i]: the fraction of the bake's cost before pass i and per vertex of it.
static bn_result gpu_pilot(gpu_context *ctx, const bake_gpu *g, const pass_desc *passes, gpu_pipeline pipes[2][3], prt_bake_push push,
                           const bake_plan *pl, uint64_t max_batch, const prt_bake_desc *desc, double *frac0, double *per_vertex)
{
    uint32_t nv = pl->v1 - pl->v0, want = nv / 100 < 256 ? 256 : nv / 100, block = (want + 7) / 8;
    double cost[1 + PRT_MAX_BOUNCES], total = 0, start = pilot_clock_s(ctx);
    prt_bake_stats scratch = {0};
    if (!nv) return BN_OK; // nothing to bake, nothing to weigh
    for (int i = pl->p0; i <= pl->p1; i++) {
        int same = -1;
        for (int q = pl->p0; q < i && same < 0; q++)
            if (passes[q].trace == passes[i].trace && passes[q].glossy == passes[i].glossy) same = q;
        if (same >= 0) {
            cost[i] = cost[same];
        } else {
            const gpu_pipeline *pipe = &pipes[passes[i].glossy][passes[i].trace];
            // Untimed first: a device may compile or page in at the first dispatch of a pipeline (lavapipe does).
            bn_result r = bake_pass(ctx, g, &passes[i], pipe, push, pl->v0, pl->v1 - pl->v0 < 64 ? pl->v1 : pl->v0 + 64, max_batch, desc,
                                    &scratch, NULL, 0, 0);
            if (r) return r;
            double t0 = pilot_clock_s(ctx), singles_s = 0;
            uint32_t baked = 0, blocks = 0, singles = 0;
            for (uint32_t b = 0; b < 12; b++) {
                // Blocks start at multiples of 64 vertices, as batches do (binding offsets stay aligned); blocks 8-11
                // are single vertices, at the starts of blocks 0, 2, 4, 6.
                uint32_t k = b < 8 ? b : 2 * (b - 8);
                uint32_t a = (pl->v0 + (uint32_t)((uint64_t)nv * (2 * k + 1) / 16)) / 64 * 64;
                if (a < pl->v0) a = pl->v0;
                uint32_t len = b < 8 ? block : 1, e = pl->v1 - a < len ? pl->v1 : a + len;
                if (a >= e) continue;
                double tb = pilot_clock_s(ctx);
                r = bake_pass(ctx, g, &passes[i], pipe, push, a, e, max_batch, desc, &scratch, NULL, 0, 0);
                if (r) return r;
                if (b < 8) baked += e - a, blocks++;
                else singles_s += pilot_clock_s(ctx) - tb, singles++;
            }
            double blocks_s = pilot_clock_s(ctx) - t0 - singles_s, fixed_s, vertex_s;
            if (!singles || !blocks) fixed_s = 0, vertex_s = blocks_s / (baked ? baked : 1);
            else prt_bake_pilot_fit(blocks_s, blocks, baked / blocks, singles_s, singles, &fixed_s, &vertex_s);
            cost[i] = prt_bake_pass_model_s(fixed_s, vertex_s, nv, max_batch) / nv + 1e-12;
            const char *kind = passes[i].glossy                     ? "glossy"
                               : passes[i].trace == PRT_TRACE_GATHER ? "gather"
                               : passes[i].trace == PRT_TRACE_ANY    ? "shadowed"
                                                                     : "unshadowed";
            log_verbose("prt bake pilot: %s pass: %.3f ms per submit, %.2f us per vertex (%u vertices in %u blocks, %u single)", kind,
                        1e3 * fixed_s, 1e6 * vertex_s, baked, blocks, singles);
        }
        total += cost[i] * nv;
    }
    double before = pilot_clock_s(ctx) - start; // the pilot is work done too: its share comes first
    total += before;
    for (int i = pl->p0; i <= pl->p1; i++) {
        frac0[i] = before / total, per_vertex[i] = cost[i] / total;
        before += cost[i] * nv;
    }
    return BN_OK;
}

// Both bake paths' start: the output's settings, then the BVH of the bake mesh (its build time and size in st). The
// transport is allocated after the BVH (prt_data_alloc, by the caller), so that the build's temporaries are gone.
static bn_result bake_start(const prt_mesh *m, const prt_settings *s, int channels, prt_data *out, rt_bvh *bvh, prt_bake_stats *st)
{
    out->settings = *s;
    out->channels = channels;
    free(out->diffuse), free(out->glossy);
    out->diffuse = out->glossy = NULL;
    double t0 = time_now_s();
    bn_result r = rt_bvh_init(bvh, &(rt_bvh_desc){.name = "prt bake mesh", .positions = m->positions, .vertex_count = m->vertex_count,
                                                  .indices = m->indices, .tri_count = m->index_count / 3});
    st->bvh_s = time_now_s() - t0;
    if (!r) st->bvh_bytes = bvh->stats.total_bytes;
    return r;
}

bn_result prt_gpu_bake(gpu_context *ctx, const prt_settings *s, const prt_bake_desc *desc, prt_data *out, prt_bake_stats *stats)
{
    prt_bake_desc dflt = {0};
    if (!desc) desc = &dflt;
    prt_bake_stats st = {0};
    double t_start = time_now_s();
    bn_result r = prt_settings_check(s, "prt bake");
    if (r) return r;
    const prt_mesh *m = &out->mesh;
    bake_gpu g = {.nk = (uint32_t)(s->order * s->order)};
    uint32_t ch = prt_channels(s), nd = g.nd = g.nk * ch, nk = g.nk;
    uint64_t range = ctx->props.limits.maxStorageBufferRange;
    uint64_t chunk = desc->chunk_vertices ? desc->chunk_vertices : range / ((uint64_t)nd * 4);
    chunk = chunk / 64 * 64; // chunk offsets stay aligned (minStorageBufferOffsetAlignment <= 256 = 64 floats * 4)
    g.chunk = chunk = chunk < 64 ? 64 : chunk;
    if ((r = check_fits(ctx, m, s, chunk))) return r;
    bake_plan pl;
    if ((r = bake_plan_make(m, s, desc, &pl))) return r;
    if (!ctx->shader_float64) {
        log_error("prt bake: the device %s has no shaderFloat64, which the watertight ray test needs (shaders/rt_ray.glsl)",
                  ctx->props.deviceName);
        return BN_EFAIL;
    }
    rt_bvh bvh;
    if ((r = bake_start(m, s, ch, out, &bvh, &st))) return r;
    bool glossy = s->transport == PRT_GLOSSY;
    if ((r = check_bvh(ctx, &bvh, m->index_count / 3)) || (r = bake_upload(ctx, m, s, &bvh, pl.init, &g))) goto done;
    st.device_bytes = g.nodes.size + g.tris.size + g.verts.size + g.indices.size + g.sh.size + g.t[0].size + g.t[1].size + g.glossy.size;

    // The passes: direct (into t[0]), then gathers alternating t[0] -> t[1] -> t[0] ...; glossy in the last one.
    int pass_count = 1 + s->bounces;
    pass_desc passes[1 + PRT_MAX_BOUNCES];
    prt_trace first = s->transport == PRT_UNSHADOWED ? PRT_TRACE_NONE : PRT_TRACE_ANY;
    for (int i = 0; i < pass_count; i++)
        passes[i] = (pass_desc){i ? PRT_TRACE_GATHER : first, glossy && i == pass_count - 1, i ? &g.t[(i - 1) % 2] : NULL, &g.t[i % 2]};
    gpu_pipeline pipes[2][3] = {{{0}}}; // [glossy][trace]
    double tp = time_now_s();
    uint32_t local = 1;
    r = subgroup_size(ctx, &local);
    for (int i = pl.p0; i <= pl.p1 && !r; i++) {
        gpu_pipeline *p = &pipes[passes[i].glossy][passes[i].trace];
        if (!p->pipeline) r = make_pipeline(ctx, s, ch, passes[i].trace, passes[i].glossy, local, p);
    }
    st.pipelines_s = time_now_s() - tp;

    uint32_t sx, sy;
    prt_strata(s->rays, &sx, &sy);
    prt_bake_push push = {.rays = s->rays, .sx = sx, .sy = sy, .seed = (uint32_t)s->seed ^ (uint32_t)(s->seed >> 32),
                          .chunk_vertices = (uint32_t)chunk};
    // Batch limits: workgroup count and the bound output ranges.
    uint64_t max_batch = MAX_BATCH / 64 * 64;
    if (range / ((uint64_t)nd * 4) < max_batch) max_batch = range / ((uint64_t)nd * 4) / 64 * 64;
    if (glossy && range / ((uint64_t)nd * nk * 4) < max_batch) max_batch = range / ((uint64_t)nd * nk * 4) / 64 * 64;
    if (max_batch < 64) max_batch = 64;
    char what[160];
    uint32_t nv = pl.v1 - pl.v0;
    snprintf(what, sizeof what, "prt bake %s order %d, %u vertices x %u rays%s", prt_transport_name(s->transport), s->order, nv, s->rays,
             pl.p1 > pl.p0 ? " per pass" : "");
    bake_progress bp = {.desc = desc};
    bool report = !desc->quiet || desc->on_progress;
    if (!r && !desc->quiet) progress_begin(&bp.prog, what, 1);
    if (!r && report) bake_progress_cb(&bp, 0); // the start of the time the ETA extrapolates
    double t_passes = time_now_s(), frac0[1 + PRT_MAX_BOUNCES] = {0}, per_vertex[1 + PRT_MAX_BOUNCES] = {0};
    if (!r && report) r = gpu_pilot(ctx, &g, passes, pipes, push, &pl, max_batch, desc, frac0, per_vertex);
    for (int i = pl.p0; i <= pl.p1 && !r; i++) {
        const pass_desc *pd = &passes[i];
        r = bake_pass(ctx, &g, pd, &pipes[pd->glossy][pd->trace], push, pl.v0, pl.v1, max_batch, desc, &st, report ? &bp : NULL,
                      frac0[i], per_vertex[i]);
        if (pd->trace != PRT_TRACE_NONE) st.rays += (uint64_t)nv * s->rays;
        st.passes++;
    }
    st.passes_s = time_now_s() - t_passes;
    if (!desc->quiet && st.passes) progress_end(&bp.prog);
    // Every submit has completed (gpu_cmd_submit_wait): what only the passes read goes before the host transport
    // is allocated for the readback (docs/scale.md "Memory").
    gpu_buffer *inputs[] = {&g.nodes, &g.tris, &g.verts, &g.indices, &g.sh, passes[pl.p1].out == &g.t[0] ? &g.t[1] : &g.t[0]};
    for (size_t i = 0; i < sizeof inputs / sizeof *inputs; i++) gpu_buffer_destroy(ctx, inputs[i]);
    if (!r) r = prt_data_alloc(out);
    uint64_t o = (uint64_t)pl.v0 * nd;
    if (!r && nv) r = gpu_buffer_readback(ctx, passes[pl.p1].out, o * 4, out->diffuse + o, (uint64_t)nv * nd * 4);
    if (!r && nv && glossy && pl.p1 == s->bounces)
        r = gpu_buffer_readback(ctx, &g.glossy, o * nk * 4, out->glossy + o * nk, (uint64_t)nv * nd * nk * 4);
    for (int a = 0; a < 2; a++)
        for (int b = 0; b < 3; b++) gpu_pipeline_destroy(ctx, &pipes[a][b]);
done:
    bake_gpu_destroy(ctx, &g);
    rt_bvh_finish(&bvh);
    if (!r && !(r = check_finite(ctx, out, nd, nk))) {
        gpu_describe(ctx, out->device, sizeof out->device);
        st.total_s = time_now_s() - t_start;
        out->bake_s = st.total_s;
    }
    if (stats) *stats = st;
    return r;
}

const char *prt_bake_path_name(prt_bake_path p)
{
    static const char *const names[] = {"auto", "gpu", "cpu"};
    return p < PRT_BAKE_PATH_COUNT ? names[p] : "?";
}

prt_bake_path prt_bake_path_resolve(const gpu_context *ctx, prt_bake_path want)
{
    if (want != PRT_BAKE_AUTO) return want;
    return ctx->props.deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU ? PRT_BAKE_CPU : PRT_BAKE_GPU;
}

// The CPU path: the same plan (vertex range, passes) through the threaded C twin.
static bn_result cpu_bake(const prt_settings *s, const prt_bake_desc *desc, prt_data *out, prt_bake_stats *st)
{
    const prt_mesh *m = &out->mesh;
    bake_plan pl;
    bn_result r = bake_plan_make(m, s, desc, &pl);
    if (r) return r;
    rt_bvh bvh;
    if ((r = bake_start(m, s, prt_channels(s), out, &bvh, st))) return r;
    if ((r = prt_data_alloc(out))) {
        rt_bvh_finish(&bvh);
        return r;
    }
    st->threads = prt_cpu_threads(desc->threads);
    uint32_t nv = pl.v1 - pl.v0;
    char what[160];
    snprintf(what, sizeof what, "prt bake %s order %d, %u vertices x %u rays%s (CPU, %u threads)", prt_transport_name(s->transport),
             s->order, nv, s->rays, pl.p1 > pl.p0 ? " per pass" : "", st->threads);
    bake_progress bp = {.desc = desc};
    if (!desc->quiet) progress_begin(&bp.prog, what, 1);
    bool report = !desc->quiet || desc->on_progress;
    if (report) bake_progress_cb(&bp, 0); // the start of the time the ETA extrapolates
    double tp = time_now_s();
    r = prt_cpu_bake_run(m, &bvh, s,
                         &(prt_cpu_run){.threads = st->threads, .range_first = pl.v0, .range_end = pl.v1, .single_pass = desc->single_pass,
                                        .pass = desc->pass, .previous = desc->previous, .progress = report ? bake_progress_cb : NULL,
                                        .user = &bp},
                         out->diffuse, out->glossy);
    st->passes_s = time_now_s() - tp;
    if (!desc->quiet) progress_end(&bp.prog);
    for (int i = pl.p0; i <= pl.p1 && !r; i++) {
        if (i > 0 || s->transport != PRT_UNSHADOWED) st->rays += (uint64_t)nv * s->rays;
        st->passes++;
    }
    rt_bvh_finish(&bvh);
    if (!r) snprintf(out->device, sizeof out->device, "%s", PRT_CPU_DEVICE);
    return r;
}

bn_result prt_bake_mesh(gpu_context *ctx, const prt_settings *s, const prt_bake_desc *desc, prt_data *out, prt_bake_stats *stats)
{
    prt_bake_desc dflt = {0};
    if (!desc) desc = &dflt;
    BN_CHECK(ctx || desc->path == PRT_BAKE_CPU); // the CPU path asked for needs no Vulkan device (prt_bake.h)
    prt_bake_path path = prt_bake_path_resolve(ctx, desc->path);
    prt_bake_stats st = {0};
    bn_result r;
    if (path == PRT_BAKE_GPU) {
        r = prt_gpu_bake(ctx, s, desc, out, &st);
    } else {
        double t0 = time_now_s();
        if (!(r = prt_settings_check(s, "prt bake")) && !(r = cpu_bake(s, desc, out, &st))) {
            const uint32_t nk = (uint32_t)(s->order * s->order);
            r = check_finite(ctx, out, nk * prt_channels(s), nk);
        }
        st.total_s = time_now_s() - t0;
        if (!r) out->bake_s = st.total_s;
    }
    st.path = path;
    char how[32] = "";
    if (path == PRT_BAKE_CPU) snprintf(how, sizeof how, ", %u thread%s", st.threads, st.threads == 1 ? "" : "s");
    if (!r)
        log_verbose("prt bake: %s path%s (%s; Vulkan device %s), %.3f s", path == PRT_BAKE_CPU ? "CPU" : "GPU", how,
                    desc->path == PRT_BAKE_AUTO ? "auto" : "asked", ctx ? ctx->props.deviceName : "none opened", st.total_s);
    if (stats) *stats = st;
    return r;
}

bn_result prt_bake_scene(gpu_context *ctx, const scene *sc, const prt_settings *s, const prt_bake_desc *desc, prt_data *out,
                         prt_bake_stats *stats)
{
    if (s->subdiv == PRT_SUBDIV_ADAPTIVE) return prt_adapt_bake_scene(ctx, sc, s, desc, out, stats);
    memset(out, 0, sizeof *out);
    bn_result r = prt_settings_check(s, "prt bake");
    if (r) return r;
    double t0 = time_now_s();
    if ((r = prt_mesh_build(sc, prt_settings_edge_m(s, sc), s->max_vertices, &out->mesh))) return r;
    double mesh_s = time_now_s() - t0;
    out->scene_hash = sc->content_hash;
    r = prt_bake_mesh(ctx, s, desc, out, stats);
    if (stats) {
        stats->mesh_s = mesh_s;
        stats->total_s += mesh_s;
    }
    if (!r) out->bake_s += mesh_s;
    if (r) prt_data_free(out);
    return r;
}

bn_result prt_load_or_bake(gpu_context *ctx, const scene *sc, const prt_settings *s, const prt_cache_use *u, prt_data *out, bool *baked)
{
    prt_cache_use none = {0};
    if (!u) u = &none;
    if (baked) *baked = false;
    char def[1024] = "", why[512] = "";
    const char *path = u->path;
    bool own = !path; // the default location: bounce's own cache folder
    if (own && prt_cache_default_path(sc, s, def, sizeof def)) path = def;
    prt_cache_status st = PRT_CACHE_MISSING;
    if (path && !u->rebake) {
        st = own ? prt_cache_read(path, sc, s, out, why, sizeof why)
                 : prt_cache_read_any(path, sc, s->transport, s->order, u->match_bounces ? s->bounces : -1, out, why, sizeof why);
        if (st == PRT_CACHE_OK) {
            log_verbose("prt: %s: %s transport, order %d, %d bounces, %u rays, %u vertices (baked in %.2f s on %s)", path,
                        prt_transport_name(out->settings.transport), out->settings.order, out->settings.bounces, out->settings.rays,
                        out->mesh.vertex_count, out->bake_s, out->device);
            return BN_OK;
        }
    }
    const char *state = u->rebake ? "rebake asked" : st == PRT_CACHE_MISSING ? "no cache yet" : st == PRT_CACHE_STALE ? "stale" : "corrupt";
    if (!path) log_info("prt: no cache folder (set BOUNCE_CACHE_DIR or HOME): baking %s transport", prt_transport_name(s->transport));
    else if (st == PRT_CACHE_MISSING || u->rebake) log_info("prt: %s: %s, baking %s transport", path, state, prt_transport_name(s->transport));
    else log_info("prt: %s is %s (%s): rebaking %s transport", path, state, why, prt_transport_name(s->transport));
    bn_result r = prt_bake_scene(ctx, sc, s, &(prt_bake_desc){.quiet = u->quiet, .path = u->path_kind, .threads = u->threads}, out, NULL);
    if (r) return r;
    if (baked) *baked = true;
    if (!path) return BN_OK;
    if (!own && st != PRT_CACHE_MISSING && !u->rebake) {
        log_warn("prt: %s was left as it is; bounce bake --force --out %s replaces it", path, path);
        return BN_OK;
    }
    // A cache that cannot be written is not a reason to fail the render: say so and go on.
    int errors = log_error_count();
    if (prt_cache_write(path, out, own || u->rebake) != BN_OK && log_error_count() > errors)
        log_warn("prt: the bake was not stored; the next run bakes again");
    return BN_OK;
}

// ---- one pass's kernel on its own (prt_bake_kernel.h: the benchmark's roofline) ----------------------------------

#include "passes/prt_bake_kernel.h"

#define X_NAME(id, name) name,
static const char *const kernel_scope_names[PRT_BAKE_KERNEL_SCOPE_COUNT] = {PRT_BAKE_KERNEL_SCOPES(X_NAME)};
#undef X_NAME

struct prt_bake_kernel_gpu {
    bake_gpu g;
    pass_desc pd;
};

static bn_result kernel_setup(gpu_context *ctx, const prt_mesh *m, const prt_settings *s, prt_trace trace, const float *previous,
                              prt_bake_kernel *out)
{
    bn_result r = prt_settings_check(s, "prt bake kernel");
    if (r) return r;
    if (trace == PRT_TRACE_GATHER ? s->bounces < 1 || !previous : s->bounces > 0 && s->transport == PRT_GLOSSY) {
        log_error("prt bake kernel: a direct pass (glossy: of a transport without bounces), or a gather pass of a transport with bounces "
                  "and its previous pass");
        return BN_EINPUT;
    }
    if (!ctx->shader_float64) {
        log_error("prt bake kernel: the device %s has no shaderFloat64 (shaders/rt_ray.glsl)", ctx->props.deviceName);
        return BN_EFAIL;
    }
    struct prt_bake_kernel_gpu *kg = out->gpu = bn_xcalloc(1, sizeof *kg);
    bake_gpu *g = &kg->g;
    g->nk = (uint32_t)(s->order * s->order), g->nd = g->nk * prt_channels(s);
    uint64_t chunk = ctx->props.limits.maxStorageBufferRange / ((uint64_t)g->nd * 4) / 64 * 64;
    g->chunk = chunk = chunk < 64 ? 64 : chunk;
    if ((r = check_fits(ctx, m, s, chunk))) return r;
    rt_bvh bvh;
    r = rt_bvh_init(&bvh, &(rt_bvh_desc){.name = "prt bake mesh", .positions = m->positions, .vertex_count = m->vertex_count,
                                         .indices = m->indices, .tri_count = m->index_count / 3});
    if (r) return r;
    out->node_count = bvh.node_count, out->tri_count = bvh.tri_count;
    const float *init[2] = {trace == PRT_TRACE_GATHER ? previous : NULL, NULL};
    if (!(r = check_bvh(ctx, &bvh, m->index_count / 3))) r = bake_upload(ctx, m, s, &bvh, init, g);
    rt_bvh_finish(&bvh);
    // The glossy matrices come with the last pass, as prt_gpu_bake's (the direct pass without bounces).
    const bool glossy = s->transport == PRT_GLOSSY && (trace == PRT_TRACE_GATHER || s->bounces == 0);
    kg->pd = (pass_desc){trace, glossy, trace == PRT_TRACE_GATHER ? &g->t[0] : NULL, trace == PRT_TRACE_GATHER ? &g->t[1] : &g->t[0]};
    out->glossy = glossy;
    if (!r) r = subgroup_size(ctx, &out->local);
    if (!r) r = make_pipeline(ctx, s, prt_channels(s), trace, glossy, out->local, &out->pipeline);
    if (!r) r = gpu_timer_create(ctx, &(gpu_timer_desc){.name = "prt.bake_kernel", .scope_names = kernel_scope_names,
                                                        .scope_count = PRT_BAKE_KERNEL_SCOPE_COUNT}, &out->timer);
    uint32_t sx, sy;
    prt_strata(s->rays, &sx, &sy);
    out->push = (prt_bake_push){.rays = s->rays, .sx = sx, .sy = sy, .seed = (uint32_t)s->seed ^ (uint32_t)(s->seed >> 32),
                                .chunk_vertices = (uint32_t)chunk};
    return r;
}

bn_result prt_bake_kernel_create(gpu_context *ctx, const prt_mesh *m, const prt_settings *s, prt_trace trace, const float *previous,
                                 prt_bake_kernel *out)
{
    memset(out, 0, sizeof *out);
    bn_result r = kernel_setup(ctx, m, s, trace, previous, out);
    if (r) prt_bake_kernel_destroy(ctx, out);
    return r;
}

void prt_bake_kernel_record(gpu_context *ctx, VkCommandBuffer cmd, prt_bake_kernel *k, uint32_t first, uint32_t count)
{
    BN_CHECK(first % 64 == 0 && count > 0 && count <= MAX_BATCH);
    gpu_timer_frame_begin(ctx, &k->timer, cmd);
    gpu_descriptor d[16];
    uint32_t n = bake_descriptors(&k->gpu->g, &k->gpu->pd, first, count, d);
    k->push.first_vertex = first;
    gpu_timer_begin(ctx, &k->timer, cmd, PRT_BAKE_KERNEL_DISPATCH);
    // The previous run wrote the same outputs: order its writes before this run's. Both barriers sit inside the
    // scope: on lavapipe a barrier is where recorded work is flushed, and its timestamps are taken when their
    // flushed work runs, so without them both stamps land together and span nothing of the dispatch (rt_gpu.c's
    // trace has the same order).
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                       VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
    gpu_bind(ctx, cmd, &k->pipeline, d, n);
    gpu_push_constants(cmd, &k->pipeline, &k->push, sizeof k->push);
    vkCmdDispatch(cmd, count, 1, 1);
    // What follows (a readback, the next run) sees the writes.
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                       VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_2_COPY_BIT | VK_PIPELINE_STAGE_2_HOST_BIT,
                       VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_TRANSFER_READ_BIT | VK_ACCESS_2_HOST_READ_BIT);
    gpu_timer_end(ctx, &k->timer, cmd, PRT_BAKE_KERNEL_DISPATCH);
}

bn_result prt_bake_kernel_read(gpu_context *ctx, const prt_bake_kernel *k, uint32_t first, uint32_t count, float *diffuse, float *glossy)
{
    const bake_gpu *g = &k->gpu->g;
    const uint64_t nd = g->nd, nk = g->nk;
    bn_result r = gpu_buffer_readback(ctx, k->gpu->pd.out, (uint64_t)first * nd * 4, diffuse, (uint64_t)count * nd * 4);
    if (!r && k->glossy && glossy) r = gpu_buffer_readback(ctx, &g->glossy, (uint64_t)first * nd * nk * 4, glossy, (uint64_t)count * nd * nk * 4);
    return r;
}

void prt_bake_kernel_destroy(gpu_context *ctx, prt_bake_kernel *k)
{
    if (k->gpu) bake_gpu_destroy(ctx, &k->gpu->g);
    free(k->gpu);
    gpu_pipeline_destroy(ctx, &k->pipeline);
    gpu_timer_destroy(ctx, &k->timer);
    memset(k, 0, sizeof *k);
}
