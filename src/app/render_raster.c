// --method raster: the foundation renderer (passes/raster.h).
#include <stdlib.h>
#include <string.h>

#include "app/options.h"
#include "app/render.h"
#include "core/log.h"
#include "passes/raster.h"

static struct {
    bool no_ambient;
} raster_opt;

static const cli_option raster_options[] = {
    {"no-ambient", NULL, "leave out the environment's unshadowed SH irradiance", OPT_FLAG, &raster_opt.no_ambient, .scope = "raster"},
    {NULL},
};

static void raster_reset(void) { raster_opt.no_ambient = false; }

static bool raster_gltf(const render_job *job)
{
    return cli_given(&job->opt->brdf) ? job->opt->brdf == RENDER_BRDF_GLTF : raster_scene_wants_gltf(job->scene);
}

static bn_result raster_check(const render_job *job)
{
    if (cli_given(&job->opt->brdf) && job->opt->brdf == RENDER_BRDF_GLOSSY) {
        log_error("render: --brdf glossy applies to --method path only (--method raster: lambert or gltf)");
        return BN_EINPUT;
    }
    return BN_OK;
}

static bn_result render_raster(render_job *job)
{
    gpu_context *ctx = job->ctx;
    const render_options *o = job->opt;
    gpu_scene gs;
    gpu_environment env;
    raster_renderer rr;
    // --sun auto: the scene's lights plus the map's sources, the remainder's SH as the ambient term, the whole map as
    // the background.
    scene lit;
    scene_light *lights = NULL;
    bn_result r = job->sun ? render_sun_scene(job, true, &lit, &lights) : BN_OK;
    if (!r) r = gpu_scene_create(ctx, job->sun ? &lit : job->scene, &gs);
    if (r) {
        free(lights);
        return r;
    }
    if ((r = gpu_environment_create(ctx, job->env, (float)o->env_scale, &env))) {
        gpu_scene_destroy(ctx, &gs);
        free(lights);
        return r;
    }
    gpu_environment_rotate(&env, job->env_rotation);
    if (job->sun && (r = render_sun_ambient(job, job->env_remainder, &env))) {
        gpu_environment_destroy(ctx, &env);
        gpu_scene_destroy(ctx, &gs);
        free(lights);
        return r;
    }
    raster_settings rs = {.width = job->camera.width, .height = job->camera.height, .shadow_size = (uint32_t)o->shadow_size,
                          .pcf_radius = (int)o->pcf_radius, .no_shadows = o->no_shadows,
                          .no_ambient = raster_opt.no_ambient, .gltf = raster_gltf(job)};
    log_verbose("raster: brdf %s%s", rs.gltf ? "gltf (split-sum environment light)" : "lambert", cli_given(&o->brdf) ? "" : " (default for this scene)");
    // The specular environment of --sun auto is the remainder, as the SH ambient is: the sources are lights now.
    gpu_environment rem = {0};
    if ((r = raster_create(ctx, &gs, &rs, &rr)) ||
        (rs.gltf && job->sun && (r = gpu_environment_create(ctx, job->env_remainder, (float)o->env_scale, &rem))) ||
        (r = raster_prepare_ibl(ctx, &rr, job->sun ? &rem : &env))) {
        gpu_environment_destroy(ctx, &rem);
        goto done;
    }
    gpu_environment_destroy(ctx, &rem);
    if (rs.gltf && env.present)
        log_verbose("raster: prefiltered environment %u layers in %.1f ms, DFG table in %.1f ms", rr.ibl.layers, rr.ibl.prefilter_ms, rr.ibl.dfg_ms);
    VkCommandBuffer cmd = gpu_cmd_begin(ctx, "render.raster");
    gpu_timer_frame_begin(ctx, &rr.timer, cmd);
    raster_record(ctx, cmd, &rr, &gs, &env, &job->camera);
    if ((r = gpu_cmd_submit_wait(ctx, cmd, &job->wall_ms))) goto done;
    gpu_timer_collect(ctx, &rr.timer);
    for (int i = 0; i < RASTER_SCOPE_COUNT; i++) {
        job->scope_names[job->scope_count] = raster_scope_names[i];
        job->scope_ms[job->scope_count++] = gpu_timer_ms(&rr.timer, i);
    }
    if ((r = image_alloc(&job->out, rs.width, rs.height, "render"))) goto done;
    r = gpu_image_readback(ctx, &rr.hdr, 0, job->out.px, (size_t)rs.width * rs.height * 16);
done:
    raster_destroy(ctx, &rr);
    gpu_environment_destroy(ctx, &env);
    gpu_scene_destroy(ctx, &gs);
    free(lights);
    return r;
}

const render_method render_method_raster = {
    .name = "raster",
    .summary = "shadow maps, G-buffer, Lambert or the glTF BRDF with the punctual lights, unshadowed SH environment light "
               "(glTF: plus the split-sum specular), emission",
    .run = render_raster,
    .check = raster_check,
    .options = raster_options,
    .reset = raster_reset,
};
