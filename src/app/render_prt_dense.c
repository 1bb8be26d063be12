// --method prt --basis pc|sg: PRT in piecewise constant or spherical Gaussians (prt/prt_dense.h, docs/bases.md). The
// transport is the Haar bake's dense per-texel transport converted to K rows per vertex (passes/prt_dense_bake.h);
// the lighting is the basis's projection of the map resampled into the same cube (GPU, passes/basis_light.h), times
// the environment's scale; the SH renderer's shading pass takes the dot product per vertex.
#include <stdlib.h>
#include <string.h>

#include "app/render.h"
#include "core/util.h"
#include "passes/basis_light.h"
#include "passes/prt_dense_bake.h"
#include "passes/prt_render.h"

bn_result render_prt_dense_check(const render_prt_dense_args *a, const double rotation[3][3])
{
    prt_haar_settings s;
    bn_result r = render_prt_haar_settings(&(render_prt_haar_args){.transport = a->haar.transport, .bounces = a->haar.bounces,
                                                                   .cube_size = a->haar.cube_size}, &s);
    if (r) return r;
    if (s.transport == PRT_INTERREFLECTED) { // the Haar bake's interreflection makes sparse Haar rows, no dense ones
        log_error("render: --transport interreflected: the %s basis is made from unshadowed or shadowed transport only",
                  basis_kind_name(a->spec.kind));
        return BN_EINPUT;
    }
    basis b;
    if ((r = prt_dense_basis(&a->spec, a->haar.cube_size, "render: --terms", &b))) return r;
    basis_finish(&b);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            if (rotation[i][j] != (i == j)) {
                log_error("render: --rotate: the %s basis relights the map as it is (rotate the map file instead)",
                          basis_kind_name(a->spec.kind));
                return BN_EINPUT;
            }
    return BN_OK;
}

// The basis's lighting coefficients (K x 3) of the job's map, times the environment's scale, by the GPU lobe
// projection (passes/basis_light.h); zero without a map.
static bn_result dense_lighting(render_job *job, const gpu_environment *env, const render_prt_dense_args *a, double *light,
                                uint32_t k)
{
    memset(light, 0, 3 * (size_t)k * sizeof *light);
    if (!job->env) return BN_OK;
    basis b;
    bn_result r = prt_dense_basis(&a->spec, a->haar.cube_size, "render lighting", &b);
    if (r) return r;
    basis_light_pass pass;
    if (!(r = basis_light_pass_create(job->ctx, &pass))) {
        basis_light_out out = {0};
        r = basis_light_project(job->ctx, &pass, &b, &env->latlong, env->scale, "environment", light, &out);
        if (!r) log_verbose("prt: %s lighting projected on the GPU in %.2f ms (cube R = %u, %u lobes)", basis_kind_name(b.desc.kind),
                            out.wall_ms, b.cube_size, b.coeff_count);
        basis_light_pass_destroy(job->ctx, &pass);
    }
    basis_finish(&b);
    return r;
}

bn_result render_prt_dense_image(render_job *job, const gpu_scene *gs, const gpu_environment *env, const render_prt_dense_args *a,
                                 bool light_only, image *out)
{
    gpu_context *ctx = job->ctx;
    bn_result r = render_prt_dense_check(a, job->env_rotation);
    if (r) return r;
    prt_haar_settings s;
    render_prt_haar_settings(&(render_prt_haar_args){.transport = a->haar.transport, .bounces = a->haar.bounces,
                                                     .cube_size = a->haar.cube_size, .max_edge_m = a->haar.max_edge_m,
                                                     .max_vertices = a->haar.max_vertices}, &s);
    prt_dense_data d = {0};
    prt_renderer pr;
    memset(&pr, 0, sizeof pr);
    double *light = NULL;
    if ((r = prt_dense_bake_scene(ctx, job->scene, &s, &a->spec, 1, false, 0, &d))) goto done;
    light = bn_try_alloc(3 * (size_t)d.coeff_count, sizeof *light, "render lighting");
    if (!light) {
        r = BN_EFAIL;
        goto done;
    }
    if ((r = dense_lighting(job, env, a, light, d.coeff_count))) goto done;
    prt_render_settings rs = {.width = job->camera.width, .height = job->camera.height, .shading = PRT_SHADING_VERTEX,
                              .timer_slots = 1, .light_only = light_only};
    if ((r = prt_renderer_create_terms(ctx, &d.mesh, d.coeff_count, d.rows, &rs, &pr))) goto done;
    prt_renderer_set_terms_lighting(&pr, light);
    VkCommandBuffer cmd = gpu_cmd_begin(ctx, "render.prt_dense");
    gpu_timer_frame_begin(ctx, &pr.timer, cmd);
    prt_record(ctx, cmd, &pr, gs, env, &job->camera);
    if ((r = render_frame_finish(job, cmd, &pr.timer, prt_scope_names, PRT_SCOPE_COUNT, &pr.hdr, out))) goto done;
    log_verbose("prt: %s basis, K = %u, %s transport from the dense bake at R = %u (%.2f s) converted in %.2f s, %u bake vertices "
                "(scene %u), %llu bytes of transport per vertex",
                basis_kind_name(a->spec.kind), d.coeff_count, prt_transport_name(s.transport), s.cube_size, d.bake_s, d.convert_s,
                d.mesh.vertex_count, job->scene->vertex_count, (unsigned long long)prt_dense_bytes_per_vertex(&d));
done:
    free(light);
    prt_renderer_destroy(ctx, &pr);
    prt_dense_data_free(&d);
    return r;
}
