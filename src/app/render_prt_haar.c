// --method prt --basis haar: PRT in Haar wavelets (passes/prt_haar_render.h, docs/wavelets.md). The transport comes
// from the Haar bake (passes/prt_haar_bake.h), the lighting from the environment resampled into the cube (rotated by
// --rotate), transformed and cut to --terms K terms by the --select rule, every frame on the GPU.
#include <stdio.h>
#include <string.h>

#include "app/render.h"
#include "core/util.h"
#include "passes/prt_haar_bake.h"
#include "passes/prt_haar_render.h"

bn_result render_prt_haar_settings(const render_prt_haar_args *a, prt_haar_settings *s)
{
    prt_haar_settings_default(s, a->transport);
    if (a->bounces >= 0) s->bounces = a->bounces;
    s->cube_size = a->cube_size;
    s->max_edge_m = a->max_edge_m;
    s->max_vertices = a->max_vertices;
    bn_result r = prt_haar_settings_check(s, "render");
    if (!r && a->bake_on != PRT_BAKE_AUTO && s->transport != PRT_INTERREFLECTED) {
        log_error("render: --bake-on: the %s Haar bake runs on the GPU only (--bake-on chooses for interreflected transport)",
                  prt_transport_name(s->transport));
        r = BN_EINPUT;
    }
    if (!r && a->terms > 6ull * s->cube_size * s->cube_size) {
        log_error("render: --terms %u: the haar basis at --cube-size %u has %u coefficients", a->terms, s->cube_size,
                  6 * s->cube_size * s->cube_size);
        r = BN_EINPUT;
    }
    return r;
}

bn_result render_prt_haar_parse_transport(const char *text, const char *what, prt_transport *t, int *bounces)
{
    const char *colon = strchr(text, ':');
    size_t n = colon ? (size_t)(colon - text) : strlen(text);
    char name[32];
    snprintf(name, sizeof name, "%.*s", (int)(n < sizeof name ? n : sizeof name - 1), text);
    long b = -1;
    if (!prt_transport_parse(name, t) || *t == PRT_GLOSSY ||
        (colon && (*t != PRT_INTERREFLECTED || !parse_int(colon + 1, 0, PRT_MAX_BOUNCES, &b)))) {
        log_error("%s: --transport %s: expected unshadowed, shadowed or interreflected[:B] (haar; B = 0 .. %d)", what, text,
                  PRT_MAX_BOUNCES);
        return BN_EINPUT;
    }
    *bounces = (int)b;
    return BN_OK;
}

bn_result render_prt_haar_load_or_bake(gpu_context *ctx, const scene *sc, const prt_haar_settings *s, const render_prt_haar_args *a,
                                       prt_haar_data *out)
{
    char def[1024] = "", why[512] = "";
    const char *path = a->cache;
    const bool own = !path;
    if (own && prt_haar_cache_default_path(sc, s, def, sizeof def)) path = def;
    prt_cache_status st = PRT_CACHE_MISSING;
    if (path && !a->rebake) {
        st = prt_haar_cache_read(path, sc, s, out, why, sizeof why);
        if (st == PRT_CACHE_OK) {
            log_verbose("prt: %s: haar %s transport, R = %u, %u vertices (baked in %.2f s)", path, prt_transport_name(s->transport),
                        s->cube_size, out->mesh.vertex_count, out->bake_s);
            return BN_OK;
        }
    }
    const char *state = a->rebake ? "rebake asked" : st == PRT_CACHE_MISSING ? "no cache yet" : st == PRT_CACHE_STALE ? "stale" : "corrupt";
    if (!path) log_info("prt: no cache folder (set BOUNCE_CACHE_DIR or HOME): baking haar %s transport", prt_transport_name(s->transport));
    else if (st == PRT_CACHE_MISSING || a->rebake) log_info("prt: %s: %s, baking haar %s transport", path, state, prt_transport_name(s->transport));
    else log_info("prt: %s is %s (%s): rebaking haar %s transport", path, state, why, prt_transport_name(s->transport));
    bn_result r = prt_haar_bake_scene(ctx, sc, s, &(prt_haar_bake_desc){.path = (prt_bake_path)a->bake_on}, out, NULL);
    if (r || !path) return r;
    if (!own && st != PRT_CACHE_MISSING && !a->rebake) {
        log_warn("prt: %s was left as it is; bounce bake --basis haar --force --out %s replaces it", path, path);
        return BN_OK;
    }
    int errors = log_error_count();
    if (prt_haar_cache_write(path, out, own || a->rebake) != BN_OK && log_error_count() > errors)
        log_warn("prt: the bake was not stored; the next run bakes again");
    return BN_OK;
}

bn_result render_prt_haar_image(render_job *job, const gpu_scene *gs, const gpu_environment *env, const render_prt_haar_args *a,
                                bool light_only, image *out)
{
    gpu_context *ctx = job->ctx;
    prt_haar_settings s;
    bn_result r = render_prt_haar_settings(a, &s);
    if (r) return r;
    prt_haar_data d = {0};
    prt_haar_renderer hr;
    memset(&hr, 0, sizeof hr);
    if ((r = render_prt_haar_load_or_bake(ctx, job->scene, &s, a, &d))) goto done;
    prt_haar_render_settings rs = {.base = {.width = job->camera.width, .height = job->camera.height, .shading = PRT_SHADING_VERTEX,
                                            .timer_slots = 1, .light_only = light_only},
                                   .terms = a->terms, .rule = a->rule};
    if ((r = prt_haar_renderer_create(ctx, &d, &rs, &hr))) goto done;
    VkCommandBuffer cmd = gpu_cmd_begin(ctx, "render.prt_haar");
    gpu_timer_frame_begin(ctx, &hr.light_pass.timer, cmd);
    gpu_timer_frame_begin(ctx, &hr.base.timer, cmd);
    prt_haar_record(ctx, cmd, &hr, gs, env, &job->camera, NULL);
    double ms;
    if ((r = gpu_cmd_submit_wait(ctx, cmd, &ms))) goto done;
    job->wall_ms += ms;
    gpu_timer_collect(ctx, &hr.light_pass.timer);
    gpu_timer_collect(ctx, &hr.base.timer);
    for (int i = 0; i < HAAR_GPU_SCOPE_COUNT; i++) {
        job->scope_names[job->scope_count] = haar_gpu_scope_names[i];
        job->scope_ms[job->scope_count++] = gpu_timer_ms(&hr.light_pass.timer, i);
    }
    for (int i = 0; i < PRT_SCOPE_COUNT; i++) {
        job->scope_names[job->scope_count] = prt_scope_names[i];
        job->scope_ms[job->scope_count++] = gpu_timer_ms(&hr.base.timer, i);
    }
    log_verbose("prt: haar basis, %s transport, R = %u, K = %u of %u (%s), %u bake vertices (scene %u), %.0f bytes of transport "
                "per vertex (%.1f entries)",
                prt_transport_name(d.settings.transport), d.settings.cube_size, hr.terms, d.coeff_count, basis_select_name(hr.rule),
                d.mesh.vertex_count, job->scene->vertex_count, prt_haar_bytes_per_vertex(&d),
                d.mesh.vertex_count ? (double)d.entry_count / d.mesh.vertex_count : 0.0);
    if ((r = image_alloc(out, job->camera.width, job->camera.height, "render"))) goto done;
    r = gpu_image_readback(ctx, &hr.base.hdr, 0, out->px, (size_t)job->camera.width * job->camera.height * 16);
done:
    prt_haar_renderer_destroy(ctx, &hr);
    prt_haar_data_free(&d);
    return r;
}
