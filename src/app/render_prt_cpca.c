// --method prt --compress cpca[:C,N][:q16]: the SH transport compressed by clustered PCA (prt/prt_cpca.h) and relit from
// the compressed form on the GPU (passes/prt_cpca_render.h). docs/prt.md "CPCA".
#include <stdlib.h>
#include <string.h>

#include "app/render.h"
#include "core/util.h"
#include "passes/prt_cpca_render.h"
#include "prt/prt_cpca_cache.h"

// spec: cpca[:C,N][:q16]. *q16: the 16-bit form asked.
static bn_result parse(const char *spec, uint32_t *clusters, uint32_t *vectors, bool *cg, bool *vg, bool *q16)
{
    char base[64];
    *q16 = prt_cpca_spec_q16(spec, base, sizeof base);
    if (strlen(spec) >= sizeof base || !prt_cpca_parse(base, clusters, vectors, cg, vg)) {
        log_error("render: --compress %s: expected cpca, cpca:C,N, cpca:q16 or cpca:C,N:q16 (C clusters >= 1, N PCA vectors per cluster "
                  ">= 0; q16: 16-bit cluster index and weights)", spec);
        return BN_EINPUT;
    }
    if (*cg && *clusters == 0) {
        log_error("render: --compress %s: at least one cluster", spec);
        return BN_EINPUT;
    }
    if (*q16 && *clusters > PRT_CPCA_Q16_MAX_CLUSTERS) {
        log_error("render: --compress %s: %u clusters, but the 16-bit form indexes at most %u", spec, *clusters, PRT_CPCA_Q16_MAX_CLUSTERS);
        return BN_EINPUT;
    }
    return BN_OK;
}

// The dimension of the transport vector of settings s at order L: (1 + L^2 if glossy) x L^2 x channels.
static uint32_t dimension(const prt_settings *s, int order)
{
    uint32_t nk = (uint32_t)(order * order);
    return (s->transport == PRT_GLOSSY ? 1 + nk : 1) * nk * prt_channels(s);
}

bn_result render_prt_cpca_check(const char *spec, const prt_settings *s, bool sh_basis, bool pixel)
{
    uint32_t c, n;
    bool cg, vg, q16;
    bn_result r = parse(spec, &c, &n, &cg, &vg, &q16);
    if (r) return r;
    if (!sh_basis) {
        log_error("render: --compress cpca applies to the sh basis only");
        return BN_EINPUT;
    }
    if (pixel) {
        log_error("render: --compress cpca: the compressed transport is shaded per vertex only (--shading pixel refused)");
        return BN_EINPUT;
    }
    uint32_t dim = dimension(s, s->order), most = dim < PRT_CPCA_MAX_VECTORS ? dim : PRT_CPCA_MAX_VECTORS;
    if (vg && n > most) {
        log_error("render: --compress %s: %u PCA vectors, but the %s transport at order %d has dimension %u (at most %u)", spec, n,
                  prt_transport_name(s->transport), s->order, dim, most);
        return BN_EINPUT;
    }
    return BN_OK;
}

bn_result render_prt_cpca_image(render_job *job, const gpu_environment *env, const gpu_scene *gs, const prt_data *d, int order,
                                const sh_coeffs *light, const char *spec, bool light_only, bool rebuild, image *out)
{
    gpu_context *ctx = job->ctx;
    uint32_t c, n;
    bool cg, vg, q16;
    bn_result r = parse(spec, &c, &n, &cg, &vg, &q16);
    if (r) return r;
    const uint32_t nk = (uint32_t)(order * order), dim = (d->glossy ? 1 + nk : 1) * nk * d->channels, nv = d->mesh.vertex_count;
    // The defaults fit small bakes; values the user gave are checked as given.
    if (!vg && n > dim) n = dim;
    if (!cg && c > nv) c = nv;
    if (cg && c > nv) {
        log_error("render: --compress %s: %u clusters, but the bake has %u vertices", spec, c, nv);
        return BN_EINPUT;
    }
    prt_cpca cp;
    prt_cpca_layout lay;
    prt_cpca_info info;
    r = prt_cpca_load_or_build(job->scene, d, order,
                               &(prt_cpca_desc){.clusters = c, .vectors = n, .refine = PRT_CPCA_DEFAULT_REFINE, .what = "render: --compress"},
                               rebuild, &cp, &lay, &info);
    if (r) return r;
    log_verbose("prt: cpca %u clusters x %u vectors of dimension %u in %.2f s%s (%u Lloyd and %u CPCA rounds): relative L2 error %.4g, "
                "%.1f bytes per vertex (f32 %u)", c, n, dim, info.seconds, info.cached ? " (from the cache)" : "", cp.lloyd_rounds,
                cp.refine_rounds, prt_cpca_rel_error(&cp), prt_cpca_bytes(&cp), 4 * dim);
    prt_cpca_q16 q = {0};
    if (q16) { // quantized after the cache (which holds the float form): the error is measured again against the vectors
        double e32 = prt_cpca_rel_error(&cp);
        float *x = prt_cpca_vectors(d, order, &lay);
        r = x ? prt_cpca_quantize(&cp, x, &q) : BN_EFAIL;
        free(x);
        if (r) {
            prt_cpca_free(&cp);
            return r;
        }
        log_verbose("prt: cpca 16-bit form: relative L2 error %.4g (f32 weights %.4g), %.1f bytes per vertex", prt_cpca_rel_error(&cp), e32,
                    prt_cpca_q16_bytes(&cp));
    }
    prt_cpca_renderer pr;
    prt_render_settings rs = {.width = job->camera.width, .height = job->camera.height, .shading = PRT_SHADING_VERTEX, .order = order,
                              .timer_slots = 1, .light_only = light_only};
    if (!(r = prt_cpca_renderer_create(ctx, &d->mesh, &cp, q16 ? &q : NULL, &lay, &rs, &pr))) {
        prt_cpca_renderer_set_lighting(&pr, light);
        VkCommandBuffer cmd = gpu_cmd_begin(ctx, "render.prt_cpca");
        gpu_timer_frame_begin(ctx, &pr.base.timer, cmd);
        prt_cpca_record(ctx, cmd, &pr, gs, env, &job->camera);
        r = render_frame_finish(job, cmd, &pr.base.timer, prt_scope_names, PRT_SCOPE_COUNT, &pr.base.hdr, out);
        prt_cpca_renderer_destroy(ctx, &pr);
    }
    prt_cpca_q16_free(&q);
    prt_cpca_free(&cp);
    return r;
}
