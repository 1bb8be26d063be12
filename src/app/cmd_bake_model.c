#include "app/cmd_bake_model.h"

#include <math.h>
#include <stdlib.h>

#include "app/app.h"
#include "app/prt_model.h"
#include "image/env_decompose.h"
#include "passes/prt_render.h"
#include "prt/prt_noise.h"

// The unwindowed lighting of map at `order` (no rotation: bake has no --rotate, render's default has none).
static bn_result map_lighting(gpu_context *ctx, const image *map, int order, sh_coeffs *out)
{
    gpu_environment g;
    bn_result r = gpu_environment_create(ctx, map, 1.0f, &g);
    if (r) return r;
    sh_coeffs raw;
    double id[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    if (!(r = prt_lighting_project(ctx, &g, order, &raw))) prt_lighting_prepare(&raw, id, &(sh_window){SH_WINDOW_NONE, 0}, out);
    gpu_environment_destroy(ctx, &g);
    return r;
}

// The cache at path when it is up to date (and not forced), else the bake written there. *baked: which.
static bn_result bake_or_keep(gpu_context *ctx, const scene *sc, const prt_settings *s, const prt_bake_desc *how, const char *path,
                              bool own, bool force, prt_data *d, prt_bake_stats *st, bool *baked)
{
    char why[256];
    *baked = false;
    if (own && !force && prt_cache_read(path, sc, s, d, why, sizeof why) == PRT_CACHE_OK) return BN_OK;
    bn_result r = prt_bake_scene(ctx, sc, s, how, d, st);
    if (r) return r;
    *baked = true;
    if ((r = prt_cache_write(path, d, force || own))) prt_data_free(d);
    return r;
}

// Render's rule (render_prt.c sun_needed): the order for the whole map, or, when no order below the bake's meets
// the target there by the truncation alone (sun_needed's prt_select_model: the noise is not in the sun's rule) and
// the map has compact sources, for the remainder after them. *used: the lighting chosen for.
static bn_result choose(gpu_context *ctx, const image *env, const prt_data *d, const float *noise, const sh_coeffs *whole, bake_model *m,
                        sh_coeffs *used)
{
    *used = *whole;
    prt_select_model(d, whole, m->target, true, &m->sel);
    bool whole_met = m->sel.met;
    prt_select_model_noise(d, noise, whole, m->target, true, &m->sel);
    if (whole_met) return BN_OK;
    env_decomposition dec;
    image rest = {0};
    bn_result r = env_decompose(env, NULL, &dec, &rest);
    if (!r && dec.count && !(r = map_lighting(ctx, &rest, d->settings.order, used))) {
        m->sun = true, m->sources = dec.count;
        prt_select_model_noise(d, noise, used, m->target, true, &m->sel);
    }
    image_free(&rest);
    return r;
}

int bake_model_main(const scene *sc, const image *env, prt_settings *s, const prt_bake_desc *how, const char *out, bool force,
                    bool json, double target, bool target_default, bool rays_given, bake_print_fn print)
{
    s->order = PRT_MAX_ORDER;
    gpu_context ctx;
    bn_result r = app_gpu_init(&ctx, false, NULL, 0);
    if (r) return exit_code(r);
    sh_coeffs whole, used;
    // Without --rays the ladder chooses them (render's prt_model_choose: from the pilot for --target-error, from the
    // default bake's rays for the default target, a rung up while the measured noise alone keeps the target).
    bake_model m = {.target = target, .target_default = target_default, .rays_chosen = !rays_given};
    prt_cache_use use = {.path_kind = how->path, .threads = how->threads};
    prt_data d = {0};
    float *noise = NULL;
    prt_bake_stats st = {0};
    bool baked = false, written = false, met = true;
    char path[1024];
    if ((r = map_lighting(&ctx, env, PRT_MAX_ORDER, &whole))) goto done;
    if (m.rays_chosen && !target_default) {
        double e0;
        if ((r = prt_model_rays(&ctx, sc, s, &use, &whole, target, &s->rays, &e0, &met))) goto done;
    }
    for (bool first = true;; first = false) {
        if (out) snprintf(path, sizeof path, "%s", out);
        else if (!prt_cache_default_path(sc, s, path, sizeof path)) {
            log_error("bake: no cache folder (set BOUNCE_CACHE_DIR or HOME), and no --out FILE");
            r = BN_EINPUT;
            goto done;
        }
        // A lower rung this run wrote to --out is replaced by the next (the file is this bake's own).
        if ((r = bake_or_keep(&ctx, sc, s, how, path, !out, force || written, &d, &st, &baked))) goto done;
        written = written || baked;
        if ((r = prt_model_noise(&ctx, sc, &d, &use, &noise))) goto done;
        // The sun is decided at the first rung (as render's sun_needed on the ladder's first bake), kept after.
        if (first && (r = choose(&ctx, env, &d, noise, &whole, &m, &used))) goto done;
        if (!first) prt_select_model_noise(&d, noise, &used, target, true, &m.sel);
        double e = NAN;
        uint32_t next = m.rays_chosen ? prt_noise_step(&d, noise, &used, target, true, &m.sel, &e, &met) : 0;
        if (!next) break;
        log_verbose("bake: %u rays leave a measured noise of %.4g, above the noise's share %g, which alone keeps the target %g; "
                    "%u rays next", s->rays, e, PRT_NOISE_SHARE * target, target, next);
        free(noise), noise = NULL;
        prt_data_free(&d);
        s->rays = next;
    }
    if (!met && target_default)
        log_verbose("bake: the default target %g: even %u rays per vertex leave a bake noise above the noise's share %g", target,
                    s->rays, PRT_NOISE_SHARE * target);
    else if (!met)
        log_warn("bake: --target-error %g: even %u rays per vertex leave a bake noise above the noise's share %g; baking %u", target,
                 s->rays, PRT_NOISE_SHARE * target, s->rays);
    if (!baked && !json) printf("up to date: %s (%u vertices, order %d; --force rebakes)\n", path, d.mesh.vertex_count, d.settings.order);
    print(sc, s, &d, baked ? &st : NULL, path, json, &m);
done:
    free(noise);
    if (d.diffuse) prt_data_free(&d);
    return app_gpu_finish(&ctx, exit_code(r));
}
