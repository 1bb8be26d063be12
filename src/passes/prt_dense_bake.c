// The dense bases' transport on the GPU: prt_dense_bake.h.
#include "passes/prt_dense_bake.h"

#include <string.h>

#include "core/util.h"
#include "passes/prt_haar_bake.h"

typedef struct sinks {
    prt_dense_builder bl[PRT_DENSE_BAKE_MAX_SPECS];
    uint32_t count;
} sinks;

static void sink(void *user, uint32_t v, const double *w)
{
    sinks *s = user;
    for (uint32_t i = 0; i < s->count; i++) prt_dense_builder_add(&s->bl[i], v, w);
}

bn_result prt_dense_bake_scene(gpu_context *ctx, const scene *sc, const prt_haar_settings *s, const basis_approx_spec *specs,
                               uint32_t count, bool quiet, uint32_t batch_vertices, prt_dense_data *out)
{
    memset(out, 0, count * sizeof *out);
    if (count < 1 || count > PRT_DENSE_BAKE_MAX_SPECS) {
        log_error("prt dense bake: %u bases at once (1..%u)", count, PRT_DENSE_BAKE_MAX_SPECS);
        return BN_EINPUT;
    }
    bn_result r = prt_haar_settings_check(s, "prt dense bake");
    if (r) return r;
    double t0 = time_now_s();
    prt_haar_data h = {0};
    prt_settings edge = {.max_edge_m = s->max_edge_m};
    if ((r = prt_mesh_build(sc, prt_settings_edge_m(&edge, sc), s->max_vertices, &h.mesh))) return r;
    h.scene_hash = sc->content_hash;
    sinks *sk = bn_xcalloc(1, sizeof *sk);
    // Each output gets the mesh's vertex count for its rows; the Haar data owns the mesh until the end, when out[0]
    // takes it and the others get copies.
    for (uint32_t i = 0; i < count && !r; i++) {
        out[i].spec = specs[i], out[i].cube_size = s->cube_size, out[i].mesh = h.mesh;
        if (!(r = prt_dense_builder_begin(&sk->bl[i], &out[i], "prt dense bake"))) sk->count = i + 1;
    }
    if (!r)
        r = prt_haar_gpu_bake(ctx, s, &(prt_haar_bake_desc){.quiet = quiet, .batch_vertices = batch_vertices, .dense_sink = sink,
                                                           .sink_user = sk}, &h, NULL);
    for (uint32_t i = 0; i < sk->count; i++) prt_dense_builder_finish(&sk->bl[i]);
    free(sk);
    for (uint32_t i = 0; i < count; i++) out[i].mesh = (prt_mesh){0};
    if (!r) {
        out[0].mesh = h.mesh;
        h.mesh = (prt_mesh){0};
        for (uint32_t i = 1; i < count && !r; i++) r = prt_mesh_copy(&out[0].mesh, &out[i].mesh);
    }
    prt_haar_data_free(&h);
    double bake_s = time_now_s() - t0;
    for (uint32_t i = 0; i < count; i++) {
        out[i].bake_s = bake_s;
        for (uint32_t j = 0; j < count; j++) out[i].bake_s -= out[j].convert_s;
    }
    if (r)
        for (uint32_t i = 0; i < count; i++) prt_dense_data_free(&out[i]);
    return r;
}
