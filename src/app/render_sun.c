// render --sun auto (issue 12, "Environment decomposition"): the compact bright sources of the map
// (image/env_decompose.h) become directional lights with shadow maps, the remainder is the environment the basis
// (raster's order-3 SH irradiance, PRT's transport) holds. docs/prt.md "Environment decomposition".
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "app/render.h"
#include "passes/raster.h"
#include "sh/sh.h"

bn_result render_sun_prepare(render_job *job, image *remainder, env_decomposition *dec)
{
    memset(remainder, 0, sizeof *remainder);
    bn_result r = env_decompose(job->env, NULL, dec, remainder);
    if (r) return r;
    log_verbose("sun: map %ux%u, median luminance %.4g, threshold %.4g, %d component%s above it, %d source%s taken out",
                job->env->width, job->env->height, dec->median_y, dec->threshold_y, dec->candidates,
                dec->candidates == 1 ? "" : "s", dec->count, dec->count == 1 ? "" : "s");
    for (int i = 0; i < dec->count; i++) {
        const env_light_source *L = &dec->light[i];
        double w[3];
        for (int a = 0; a < 3; a++)
            w[a] = job->env_rotation[a][0] * L->dir[0] + job->env_rotation[a][1] * L->dir[1] + job->env_rotation[a][2] * L->dir[2];
        double s = job->opt->env_scale;
        log_verbose("sun %d: towards (%.4f, %.4f, %.4f) (elevation %.2f deg), solid angle %.3g sr (%.3g sr of texels, "
                    "radius %.2f deg), illuminance %.4g lux (RGB %.4g %.4g %.4g), %.1f %% of the map's irradiance facing it",
                    i, w[0], w[1], w[2], asin(fmax(-1.0, fmin(1.0, w[1]))) * 180 / M_PI, L->source_sr, L->region_sr,
                    L->radius_deg, s * L->illuminance_y, s * L->illuminance[0], s * L->illuminance[1], s * L->illuminance[2],
                    100 * L->share);
    }
    if (!dec->count) log_verbose("sun: no compact source in %s: the whole map stays in the environment", job->env_spec);
    return BN_OK;
}

// The scene seen by the direct pass: a shallow copy of job's scene whose lights are its own (keep) and the extracted
// sources. *storage owns the light array (free it); the copy must not be scene_free'd.
bn_result render_sun_scene(const render_job *job, bool keep, scene *lit, scene_light **storage)
{
    const scene *sc = job->scene;
    const env_decomposition *dec = job->sun;
    uint32_t own = keep ? sc->light_count : 0, n = own + (uint32_t)dec->count;
    *lit = *sc;
    *storage = bn_try_alloc(n + 1, sizeof **storage, "lights");
    if (!*storage) return BN_EFAIL;
    if (own) memcpy(*storage, sc->lights, own * sizeof **storage);
    for (int i = 0; i < dec->count; i++) {
        const env_light_source *L = &dec->light[i];
        scene_light *l = &(*storage)[own + i];
        memset(l, 0, sizeof *l);
        snprintf(l->name, sizeof l->name, "env.sun%d", i);
        l->type = SCENE_LIGHT_DIRECTIONAL;
        double m = fmax(L->illuminance[0], fmax(L->illuminance[1], L->illuminance[2])), w[3], len = 0;
        for (int c = 0; c < 3; c++) l->color[c] = m > 0 ? (float)fmax(0.0, L->illuminance[c] / m) : 0;
        l->intensity = (float)(m * job->opt->env_scale);
        for (int a = 0; a < 3; a++) {
            w[a] = job->env_rotation[a][0] * L->dir[0] + job->env_rotation[a][1] * L->dir[1] + job->env_rotation[a][2] * L->dir[2];
            len += w[a] * w[a];
        }
        for (int a = 0; a < 3; a++) l->direction[a] = (float)(-w[a] / sqrt(len)); // travels away from the source
    }
    lit->lights = *storage;
    lit->light_count = n;
    return BN_OK;
}

// The raster renderer's ambient term from the remainder: its order-3 SH irradiance (double precision on the CPU,
// the reference the GPU projection equals), scaled and rotated as gpu_environment_create + rotate would.
bn_result render_sun_ambient(const render_job *job, const image *remainder, gpu_environment *env)
{
    sh_coeffs c;
    bn_result r = sh_project_latlong_d(3, remainder, "environment remainder", &c);
    if (r) return r;
    sh_irradiance(&c, &c);
    for (int i = 0; i < 9; i++)
        for (int k = 0; k < 3; k++) env->sh_irradiance_map[i][k] = (float)(c.c[i][k] * job->opt->env_scale);
    gpu_environment_rotate(env, job->env_rotation);
    return BN_OK;
}

// The extracted sources' direct light with shadow maps, the emission and the background (the original map), without
// the ambient term: the raster pass of --method raster, for --method prt to add its light-only frame to.
bn_result render_sun_direct(render_job *job, gpu_scene *lit, const gpu_environment *env, image *out)
{
    gpu_context *ctx = job->ctx;
    raster_settings rs = {.width = job->camera.width, .height = job->camera.height, .shadow_size = 1024, .pcf_radius = 1,
                          .no_ambient = true};
    raster_renderer rr;
    bn_result r = raster_create(ctx, lit, &rs, &rr);
    if (r) return r;
    VkCommandBuffer cmd = gpu_cmd_begin(ctx, "render.sun");
    gpu_timer_frame_begin(ctx, &rr.timer, cmd);
    raster_record(ctx, cmd, &rr, lit, env, &job->camera);
    r = render_frame_finish(job, cmd, &rr.timer, raster_scope_names, RASTER_SCOPE_COUNT, &rr.hdr, out);
    raster_destroy(ctx, &rr);
    return r;
}
