// The dense bases' transport on the GPU: prt_dense_bake.h.
#include "passes/prt_dense_bake.h"

#include <string.h>

#include "core/util.h"
#include "passes/prt_haar_bake.h"

static void sink(void *user, uint32_t v, const double *w) { prt_dense_builder_add(user, v, w); }

bn_result prt_dense_bake_scene(gpu_context *ctx, const scene *sc, const prt_haar_settings *s, const basis_approx_spec *spec,
                               bool quiet, uint32_t batch_vertices, prt_dense_data *out)
{
    memset(out, 0, sizeof *out);
    bn_result r = prt_haar_settings_check(s, "prt dense bake");
    if (r) return r;
    double t0 = time_now_s();
    prt_haar_data h = {0};
    prt_settings edge = {.max_edge_m = s->max_edge_m};
    if ((r = prt_mesh_build(sc, prt_settings_edge_m(&edge, sc), s->max_vertices, &h.mesh))) return r;
    h.scene_hash = sc->content_hash;
    // The builder needs the mesh's vertex count; the Haar data keeps the mesh, which moves to out at the end.
    out->spec = *spec, out->cube_size = s->cube_size, out->mesh = h.mesh;
    prt_dense_builder bl;
    if ((r = prt_dense_builder_begin(&bl, out, "prt dense bake"))) {
        memset(&out->mesh, 0, sizeof out->mesh);
        prt_haar_data_free(&h);
        return r;
    }
    r = prt_haar_gpu_bake(ctx, s, &(prt_haar_bake_desc){.quiet = quiet, .batch_vertices = batch_vertices, .dense_sink = sink,
                                                       .sink_user = &bl}, &h, NULL);
    prt_dense_builder_finish(&bl);
    h.mesh = (prt_mesh){0}; // owned by out
    prt_haar_data_free(&h);
    out->bake_s = time_now_s() - t0 - out->convert_s;
    if (r) prt_dense_data_free(out);
    return r;
}
