// The adaptive bake loop (prt_adapt_bake.h).
#include "passes/prt_adapt_bake.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"

static void add_stats(prt_bake_stats *sum, const prt_bake_stats *st)
{
    sum->total_s += st->total_s, sum->bvh_s += st->bvh_s, sum->pipelines_s += st->pipelines_s, sum->passes_s += st->passes_s;
    sum->rays += st->rays, sum->passes += st->passes, sum->dispatches += st->dispatches;
    if (st->device_bytes > sum->device_bytes) sum->device_bytes = st->device_bytes;
    sum->path = st->path, sum->threads = st->threads;
}

bn_result prt_adapt_bake_range(gpu_context *ctx, const prt_adapt_mesh *a, const prt_settings *s, const prt_bake_desc *desc, uint32_t v0,
                               uint32_t v1, float *transport, prt_bake_stats *stats)
{
    if (s->bounces != 0 || s->transport == PRT_GLOSSY || v0 >= v1 || v1 > a->vertex_count) {
        log_error("prt adapt: vertices %u..%u of %u with %s transport cannot be baked as a round", v0, v1, a->vertex_count,
                  prt_transport_name(s->transport));
        return BN_EINPUT;
    }
    prt_data tmp = {0};
    prt_adapt_mesh_view(a, &tmp.mesh);
    prt_bake_desc d = desc ? *desc : (prt_bake_desc){0};
    // Only [v0, v1) is baked (the GPU path aligns its binding offsets itself, prt_bake.c bake_pass) and copied out.
    d.range_first = v0, d.range_end = v1, d.single_pass = false;
    bn_result r = prt_bake_mesh(ctx, s, &d, &tmp, stats);
    size_t nk = (size_t)s->order * s->order;
    if (!r) memcpy(transport + (size_t)v0 * nk, tmp.diffuse + (size_t)v0 * nk, (size_t)(v1 - v0) * nk * sizeof(float));
    free(tmp.diffuse), free(tmp.glossy); // the mesh is a's
    return r;
}

// The rounds: bake the coarse mesh, then split and bake the new vertices until nothing is split. *t grows with a.
static bn_result refine(gpu_context *ctx, prt_adapt_mesh *a, const prt_settings *sd, float error, float h0, uint32_t budget,
                        const prt_bake_desc *desc, float **t, prt_bake_stats *sum)
{
    size_t nk = (size_t)sd->order * sd->order;
    prt_bake_stats st;
    bn_result r = prt_adapt_bake_range(ctx, a, sd, desc, 0, a->vertex_count, *t, &st);
    if (!r) add_stats(sum, &st);
    while (!r && a->levels < PRT_ADAPT_MAX_LEVELS) {
        uint32_t old = a->vertex_count, split;
        if ((r = prt_adapt_split(a, *t, sd->order, 1, error, h0, budget, &split)) || !split) break;
        float *grown = realloc(*t, (size_t)a->vertex_count * nk * sizeof(float));
        if (!grown) {
            log_error("prt adapt: out of memory for the transport of %u vertices", a->vertex_count);
            return BN_EFAIL;
        }
        *t = grown;
        log_verbose("prt adapt: round %u: %u edges split, %u vertices", a->levels, split, a->vertex_count);
        if (!(r = prt_adapt_bake_range(ctx, a, sd, desc, old, a->vertex_count, *t, &st))) add_stats(sum, &st);
    }
    return r;
}

bn_result prt_adapt_bake_scene(gpu_context *ctx, const scene *sc, const prt_settings *s, const prt_bake_desc *desc, prt_data *out,
                               prt_bake_stats *stats)
{
    memset(out, 0, sizeof *out);
    bn_result r = prt_settings_check(s, "prt bake");
    if (r) return r;
    double t0 = time_now_s();
    prt_mesh coarse;
    if ((r = prt_mesh_build(sc, prt_settings_edge_m(s, sc), s->max_vertices, &coarse))) return r;
    // h0: the coarse mesh's longest edge (the scene's own when it is finer than --max-edge asks).
    float h0 = (float)prt_mesh_max_edge(&coarse);
    uint32_t budget = s->max_vertices ? s->max_vertices : (sc->vertex_count > PRT_DEFAULT_VERTEX_BUDGET ? sc->vertex_count : PRT_DEFAULT_VERTEX_BUDGET);
    // The rounds' transport: the direct pass of s (shadowed for the transports with bounces), one channel.
    prt_settings sd = *s;
    if (sd.transport == PRT_INTERREFLECTED || sd.transport == PRT_GLOSSY) sd.transport = PRT_SHADOWED;
    sd.bounces = 0;
    prt_adapt_mesh a;
    r = prt_adapt_mesh_init(&a, &coarse);
    prt_mesh_free(&coarse);
    if (r) return r;
    float *t = bn_try_alloc((size_t)a.vertex_count * sd.order * sd.order, sizeof(float), "PRT adaptive transport"), *final_t = NULL;
    prt_bake_stats sum = {0};
    r = t ? refine(ctx, &a, &sd, s->subdiv_error, h0, budget, desc, &t, &sum) : BN_EFAIL;
    if (!r) r = prt_adapt_finish(&a, sc, t, (size_t)sd.order * sd.order, &out->mesh, &final_t);
    prt_adapt_mesh_free(&a);
    free(t);
    out->scene_hash = sc->content_hash;
    if (!r && (s->bounces > 0 || s->transport == PRT_GLOSSY)) {
        prt_bake_stats st;
        if (!(r = prt_bake_mesh(ctx, s, desc, out, &st))) add_stats(&sum, &st);
    } else if (!r) {
        out->settings = *s;
        out->channels = 1;
        out->diffuse = final_t, final_t = NULL;
        if (sum.path == PRT_BAKE_CPU) snprintf(out->device, sizeof out->device, "%s", PRT_CPU_DEVICE);
        else gpu_describe(ctx, out->device, sizeof out->device);
    }
    free(final_t);
    double total = time_now_s() - t0;
    sum.mesh_s = total - sum.total_s;
    sum.total_s = total;
    if (!r) {
        out->bake_s = total;
        log_verbose("prt adapt: %u vertices after %u rounds (budget %u, --subdiv-error %g), %.3f s", out->mesh.vertex_count,
                    out->mesh.passes, budget, (double)s->subdiv_error, total);
    }
    if (stats) *stats = sum;
    if (r) prt_data_free(out);
    return r;
}
