// --method prt --basis pc|sg: PRT in piecewise constant or spherical Gaussians (prt/prt_dense.h, docs/bases.md). The
// transport is the Haar bake's dense per-texel transport converted to K rows per vertex (passes/prt_dense_bake.h),
// read from the basis cache (prt/prt_basis_cache.h) when it holds them;
// the lighting is the basis's projection of the map resampled into the same cube (GPU, passes/basis_light.h), times
// the environment's scale, the map turned by --rotate while resampling (basis_light_project_rotated, as the
// viewer's turned map); the SH renderer's shading pass takes the dot product per vertex.
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "app/render.h"
#include "basis/sg.h"
#include "core/util.h"
#include "passes/basis_light.h"
#include "passes/prt_dense_bake.h"
#include "passes/prt_render.h"
#include "prt/prt_basis_cache.h"
#include "prt/prt_part.h"

bn_result render_prt_dense_check(const render_prt_dense_args *a, const char *what)
{
    prt_haar_settings s;
    bn_result r = render_prt_haar_settings(&(render_prt_haar_args){.transport = a->haar.transport, .bounces = a->haar.bounces,
                                                                   .cube_size = a->haar.cube_size}, &s);
    if (r) return r;
    if (s.transport == PRT_INTERREFLECTED) { // the Haar bake's interreflection makes sparse Haar rows, no dense ones
        log_error("%s: --transport interreflected: the %s basis is made from unshadowed or shadowed transport only", what,
                  basis_kind_name(a->spec.kind));
        return BN_EINPUT;
    }
    basis b;
    char terms[64];
    snprintf(terms, sizeof terms, "%s: --terms", what);
    if ((r = prt_dense_basis(&a->spec, a->haar.cube_size, terms, &b))) return r;
    basis_finish(&b);
    return BN_OK;
}

static void haar_settings(const render_prt_dense_args *a, prt_haar_settings *s)
{
    render_prt_haar_settings(&(render_prt_haar_args){.transport = a->haar.transport, .bounces = a->haar.bounces,
                                                     .cube_size = a->haar.cube_size, .max_edge_m = a->haar.max_edge_m,
                                                     .max_vertices = a->haar.max_vertices}, s);
}

// The cache key of the rows a asks for on mesh m (prt_mesh_build's mesh of the bake settings).
static void dense_key(const scene *sc, const render_prt_dense_args *a, const prt_haar_settings *s, const prt_mesh *m,
                      prt_basis_cache_key *k)
{
    *k = (prt_basis_cache_key){.kind = a->spec.kind, .terms = a->spec.terms, .channels = 1, .cube_size = s->cube_size,
                               .sharpness = a->spec.kind == BASIS_SG ? sg_sharpness(a->spec.terms) : 0, .transport = s->transport,
                               .scene_hash = sc->content_hash,
                               .source_key = prt_basis_cache_haar_key(s->transport, s->cube_size, s->max_edge_m, s->max_vertices),
                               .mesh_hash = prt_mesh_hash(m), .vertex_count = m->vertex_count};
}

bn_result render_prt_dense_load_or_bake(gpu_context *ctx, const scene *sc, const render_prt_dense_args *a, prt_dense_data *out)
{
    memset(out, 0, sizeof *out);
    prt_haar_settings s;
    haar_settings(a, &s);
    prt_mesh m = {0};
    prt_settings edge = {.max_edge_m = s.max_edge_m};
    bn_result r = prt_mesh_build(sc, prt_settings_edge_m(&edge, sc), s.max_vertices, &m);
    if (r) return r;
    prt_basis_cache_key k;
    dense_key(sc, a, &s, &m, &k);
    char def[1024] = "", why[512] = "";
    const char *path = a->haar.cache, *name = basis_kind_name(a->spec.kind);
    const bool own = !path;
    if (own && prt_basis_cache_default_path(sc, &k, def, sizeof def)) path = def;
    prt_cache_status st = PRT_CACHE_MISSING;
    void *rows = NULL;
    if (path && !a->haar.rebake && (st = prt_basis_cache_read(path, &k, &rows, &out->bake_s, NULL, why, sizeof why)) == PRT_CACHE_OK) {
        *out = (prt_dense_data){.spec = a->spec, .cube_size = s.cube_size, .mesh = m, .coeff_count = k.terms, .rows = rows,
                                .bake_s = out->bake_s};
        log_verbose("prt: %s: %s rows, K = %u, %s transport, R = %u, %u vertices (baked in %.2f s)", path, name, k.terms,
                    prt_transport_name(s.transport), s.cube_size, m.vertex_count, out->bake_s);
        return BN_OK;
    }
    prt_mesh_free(&m);
    const char *state = a->haar.rebake ? "rebake asked" : st == PRT_CACHE_MISSING ? "no cache yet" : st == PRT_CACHE_STALE ? "stale" : "corrupt";
    if (!path) log_info("prt: no cache folder (set BOUNCE_CACHE_DIR or HOME): baking %s rows", name);
    else if (st == PRT_CACHE_MISSING || a->haar.rebake) log_info("prt: %s: %s, baking %s rows", path, state, name);
    else log_info("prt: %s is %s (%s): rebaking %s rows", path, state, why, name);
    if ((r = prt_dense_bake_scene(ctx, sc, &s, &a->spec, 1, false, 0, out)) || !path) return r;
    if (!own && st != PRT_CACHE_MISSING && !a->haar.rebake) {
        log_warn("prt: %s was left as it is; --rebake --cache %s replaces it", path, path);
        return BN_OK;
    }
    int errors = log_error_count();
    if (prt_basis_cache_write(path, &k, out->rows, out->bake_s + out->convert_s, 0, own || a->haar.rebake) != BN_OK &&
        log_error_count() > errors)
        log_warn("prt: the %s rows were not stored; the next run bakes again", name);
    return BN_OK;
}

bn_result render_prt_dense_lighting(gpu_context *ctx, const gpu_environment *env, const double rotation[3][3],
                                    const render_prt_dense_args *a, double *light)
{
    basis b;
    bn_result r = prt_dense_basis(&a->spec, a->haar.cube_size, "prt lighting", &b);
    if (r) return r;
    memset(light, 0, 3 * (size_t)b.coeff_count * sizeof *light);
    basis_light_pass pass;
    if (env->present && !(r = basis_light_pass_create(ctx, &pass))) {
        basis_light_out out = {0};
        r = basis_light_project_rotated(ctx, &pass, &b, &env->latlong, rotation, env->scale, "environment", light, &out);
        if (!r) log_verbose("prt: %s lighting projected on the GPU in %.2f ms (cube R = %u, %u lobes)", basis_kind_name(b.desc.kind),
                            out.wall_ms, b.cube_size, b.coeff_count);
        basis_light_pass_destroy(ctx, &pass);
    }
    basis_finish(&b);
    return r;
}

bn_result render_prt_dense_setup(gpu_context *ctx, const scene *sc, const gpu_environment *env, const double rotation[3][3],
                                 const render_prt_dense_args *a, const prt_render_settings *rs, prt_dense_data *d, prt_renderer *pr)
{
    memset(pr, 0, sizeof *pr);
    double *light = NULL;
    bn_result r = render_prt_dense_load_or_bake(ctx, sc, a, d);
    if (!r && !(light = bn_try_alloc(3 * (size_t)d->coeff_count, sizeof *light, "prt lighting"))) r = BN_EFAIL;
    if (!r) r = render_prt_dense_lighting(ctx, env, rotation, a, light);
    prt_render_settings vs = *rs;
    vs.shading = PRT_SHADING_VERTEX;
    if (!r) r = prt_renderer_create_terms(ctx, &d->mesh, d->coeff_count, d->rows, &vs, pr);
    if (!r) prt_renderer_set_terms_lighting(pr, light);
    free(light);
    if (r) prt_dense_data_free(d);
    return r;
}

bn_result render_prt_dense_image(render_job *job, const gpu_scene *gs, const gpu_environment *env, const render_prt_dense_args *a,
                                 bool light_only, image *out)
{
    gpu_context *ctx = job->ctx;
    bn_result r = render_prt_dense_check(a, "render");
    if (r) return r;
    prt_haar_settings s;
    haar_settings(a, &s);
    prt_dense_data d = {0};
    prt_renderer pr;
    prt_render_settings rs = {.width = job->camera.width, .height = job->camera.height, .timer_slots = 1, .light_only = light_only};
    if ((r = render_prt_dense_setup(ctx, job->scene, env, job->env_rotation, a, &rs, &d, &pr))) return r;
    VkCommandBuffer cmd = gpu_cmd_begin(ctx, "render.prt_dense");
    gpu_timer_frame_begin(ctx, &pr.timer, cmd);
    prt_record(ctx, cmd, &pr, gs, env, &job->camera);
    if (!(r = render_frame_finish(job, cmd, &pr.timer, prt_scope_names, PRT_SCOPE_COUNT, &pr.hdr, out)))
        log_verbose("prt: %s basis, K = %u, %s transport from the dense bake at R = %u (%.2f s) converted in %.2f s, %u bake vertices "
                    "(scene %u), %llu bytes of transport per vertex",
                    basis_kind_name(a->spec.kind), d.coeff_count, prt_transport_name(s.transport), s.cube_size, d.bake_s, d.convert_s,
                    d.mesh.vertex_count, job->scene->vertex_count, (unsigned long long)prt_dense_bytes_per_vertex(&d));
    prt_renderer_destroy(ctx, &pr);
    prt_dense_data_free(&d);
    return r;
}
