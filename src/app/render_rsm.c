// --method rsm: reflective shadow maps on top of the foundation renderer (passes/rsm.h, docs/rsm.md).
#include <stdlib.h>
#include <string.h>

#include "app/render.h"
#include "core/util.h"
#include "passes/rsm.h"
#include "passes/rsm_select.h"
#include "passes/rsm_temporal.h"

static const char *const weight_names[] = {"normalized", "paper", NULL};
static const char *const env_light_names[] = {"prt", "sh", NULL};
static const char *const pattern_names[] = {"interleaved", "fixed", "rotated", NULL};
static const char *const sampling_names[] = {"pattern", "flux", NULL};

static struct {
    long rsm_size, lowres, temporal;
    const char *samples, *filter, *visibility;
    int pattern, sampling;
    double r_max, indirect_scale, temporal_relax;
    int weights, env_light;
    bool rotate, aov;
} rsm_opt;

static const cli_option rsm_options[] = {
    {"rsm-size", "N", "reflective shadow map texels per side (default 256)", OPT_INT, &rsm_opt.rsm_size, 16, RSM_MAX_SIZE, .scope = "rsm"},
    {"samples", "N|all", "RSM texels gathered per pixel and light (default 224), or all: every texel", OPT_STRING, &rsm_opt.samples, .scope = "rsm"},
    {"rmax", "R", "sampling radius in RSM texture units, the map being [0,1]^2 (default 0.85)", OPT_FLOAT, &rsm_opt.r_max, 1e-4, 2, .scope = "rsm"},
    {"indirect-scale", "K", "multiply the indirect light by K (default 1: physically scaled)", OPT_FLOAT, &rsm_opt.indirect_scale, 0, 1e6, .scope = "rsm"},
    {"lowres", "F", "gather every F-th pixel in x and y, interpolate the rest, recompute where that fails (default 4; 1 = every pixel)",
     OPT_INT, &rsm_opt.lowres, 1, 64, .scope = "rsm"},
    {"weights", "W", "normalized (unbiased estimator, default) or paper (the xi1^2 weights of Dachsbacher & Stamminger)", OPT_CHOICE,
     &rsm_opt.weights, 0, 0, weight_names, .scope = "rsm"},
    {"rotate-pattern", NULL, "rotate the sample pattern per pixel by a hash (= --pattern rotated)", OPT_FLAG, &rsm_opt.rotate, .scope = "rsm"},
    {"pattern", "P", "sample pattern: interleaved (16 rotations over every 4x4 tile of gathering cells, default), fixed (the paper's, "
     "the same everywhere) or rotated (per pixel by a hash)", OPT_CHOICE, &rsm_opt.pattern, 0, 0, pattern_names, .scope = "rsm"},
    {"filter", "none|atrous[:N]", "filter of the indirect light: atrous (N edge-stopping a-trous passes on the gathering grid, "
     "default 2; the default when sampling) or none (the default with --samples all)", OPT_STRING, &rsm_opt.filter, .scope = "rsm"},
    {"sampling", "S", "how texels are chosen: pattern (the pattern around the pixel's projection alone, default) or flux (half of N "
     "drawn in proportion to the texels' flux, combined with the pattern by multiple importance sampling)", OPT_CHOICE,
     &rsm_opt.sampling, 0, 0, sampling_names, .scope = "rsm"},
    {"visibility", "none|rsm|screen|both[:K]", "indirect visibility: none (ignored, the paper's method, default), or each "
     "gathered texel's segment to the pixel marched in K steps (default 3) against the RSM's depth (rsm), the camera's depth "
     "(screen) or both (blocked where hidden in both views); not with --sampling flux", OPT_STRING, &rsm_opt.visibility, .scope = "rsm"},
    {"temporal", "F", "render F frames with the pattern turned per frame, each accumulated with the last by reprojection and "
     "history rejection as the viewer does (a running mean capped at 32 frames), and write the last (default: one frame)",
     OPT_INT, &rsm_opt.temporal, 1, 4096, .scope = "rsm"},
    {"temporal-relax", "M0", "with --temporal: a pixel with n frames of history gets m0 / (m0 + n) of the a-trous filter's "
     "change (the rest is its unfiltered value; default 8), 0: the full filter every frame", OPT_FLOAT, &rsm_opt.temporal_relax, 0, 1e6,
     .scope = "rsm"},
    {"env-light", "prt|sh", "how an environment map lights the scene: prt (shadowed PRT transport with the --method prt options, "
     "default) or sh (the raster renderer's unshadowed SH irradiance)", OPT_CHOICE, &rsm_opt.env_light, 0, 0, env_light_names, .scope = "rsm"},
    {"aov", NULL, "also write the layers direct (direct light, emission, background; the SH environment light with --env-light sh), "
     "indirect and, with an environment map and --env-light prt, environment", OPT_FLAG, &rsm_opt.aov, .scope = "rsm"},
    {NULL},
};

static void rsm_reset(void)
{
    rsm_opt.rsm_size = RSM_DEFAULT_SIZE;
    rsm_opt.lowres = RSM_DEFAULT_LOWRES;
    rsm_opt.temporal = 1;
    rsm_opt.temporal_relax = RSM_TEMPORAL_DEFAULT_M0;
    rsm_opt.samples = rsm_opt.filter = rsm_opt.visibility = NULL;
    rsm_opt.pattern = rsm_opt.sampling = 0;
    rsm_opt.r_max = RSM_DEFAULT_RMAX;
    rsm_opt.indirect_scale = 1;
    rsm_opt.weights = rsm_opt.env_light = 0;
    rsm_opt.rotate = rsm_opt.aov = false;
}

static bn_result parse_samples(uint32_t *out)
{
    long n;
    if (!rsm_opt.samples) {
        *out = RSM_DEFAULT_SAMPLES;
    } else if (!strcmp(rsm_opt.samples, "all")) {
        *out = 0;
    } else if (parse_int(rsm_opt.samples, 1, RSM_MAX_SAMPLES, &n)) {
        *out = (uint32_t)n;
    } else {
        log_error("render: --samples %s: expected a count in [1, %u] or 'all'", rsm_opt.samples, RSM_MAX_SAMPLES);
        return BN_EINPUT;
    }
    return BN_OK;
}

static bn_result add_aov(render_job *job, const char *name, gpu_image *img)
{
    size_t n = (size_t)img->width * img->height * 4;
    float *px = bn_try_alloc(n, sizeof *px, "AOV");
    if (!px) return BN_EFAIL;
    bn_result r = gpu_image_readback(job->ctx, img, 0, px, n * sizeof *px);
    if (r) {
        free(px);
        return r;
    }
    job->aov_storage[job->aov_count] = px;
    job->aovs[job->aov_count++] = (exr_layer){.name = name, .channels = 4, .data = px};
    return BN_OK;
}

// The PRT environment light (light only) added to the RSM image; the "environment" AOV when asked.
static bn_result add_environment(render_job *job, const gpu_scene *gs, const gpu_environment *env)
{
    image e = {0};
    bn_result r = render_prt_image(job, gs, env, true, &e);
    if (r) return r;
    size_t n = (size_t)e.width * e.height * 4;
    for (size_t i = 0; i < n; i++)
        if (i % 4 != 3) job->out.px[i] += e.px[i];
    if (rsm_opt.aov) {
        job->aov_storage[job->aov_count] = e.px; // ownership moves to the job
        job->aovs[job->aov_count++] = (exr_layer){.name = "environment", .channels = 4, .data = e.px};
        return BN_OK;
    }
    image_free(&e);
    return BN_OK;
}

// --filter none|atrous[:N] -> settings (filter 0 and passes 0 when not given: the renderer's defaults).
static bn_result parse_filter(uint32_t *filter, uint32_t *passes)
{
    *filter = RSM_FILTER_DEFAULT, *passes = 0;
    const char *f = rsm_opt.filter;
    if (!f) return BN_OK;
    long n;
    if (!strcmp(f, "none")) {
        *filter = RSM_FILTER_NONE;
    } else if (!strcmp(f, "atrous")) {
        *filter = RSM_FILTER_ATROUS;
    } else if (!strncmp(f, "atrous:", 7) && parse_int(f + 7, 1, RSM_MAX_FILTER_PASSES, &n)) {
        *filter = RSM_FILTER_ATROUS, *passes = (uint32_t)n;
    } else {
        log_error("render: --filter %s: expected none, atrous or atrous:N with N in [1, %u]", f, RSM_MAX_FILTER_PASSES);
        return BN_EINPUT;
    }
    return BN_OK;
}

// --visibility none|rsm|screen|both[:K] -> settings (0 when not given: the renderer's defaults); refused with flux
// sampling, which has no visibility (rsm_create would refuse it too, less plainly).
static bn_result parse_visibility(uint32_t *mode, uint32_t *steps)
{
    *mode = RSM_VISIBILITY_DEFAULT, *steps = 0;
    const char *v = rsm_opt.visibility;
    if (!v) return BN_OK;
    static const char *const names[] = {"none", "rsm", "screen", "both"};
    static const uint32_t modes[] = {RSM_VISIBILITY_NONE, RSM_VISIBILITY_RSM, RSM_VISIBILITY_SCREEN, RSM_VISIBILITY_BOTH};
    for (int i = 0; i < 4; i++) {
        size_t n = strlen(names[i]);
        long k;
        if (strncmp(v, names[i], n)) continue;
        if (v[n] == 0) *mode = modes[i];
        else if (i > 0 && v[n] == ':' && parse_int(v + n + 1, 1, RSM_MAX_VIS_STEPS, &k)) *mode = modes[i], *steps = (uint32_t)k;
    }
    if (*mode == RSM_VISIBILITY_DEFAULT) {
        log_error("render: --visibility %s: expected none, rsm, screen or both, optionally :K with K in [1, %u] steps", v, RSM_MAX_VIS_STEPS);
        return BN_EINPUT;
    }
    if (*mode != RSM_VISIBILITY_NONE && rsm_opt.sampling == 1) {
        log_error("render: --visibility %s does not apply with --sampling flux (its flux-drawn texels have no visibility yet)", v);
        return BN_EINPUT;
    }
    return BN_OK;
}

// --brdf: glossy receivers with the glTF BRDF (docs/rsm.md "Glossy receivers"); the default is raster's.
static bool rsm_gltf(const render_job *job)
{
    return cli_given(&job->opt->brdf) ? job->opt->brdf == RENDER_BRDF_GLTF : raster_scene_wants_gltf(job->scene);
}

// --target-error chooses N and the filter for the normalised estimator of one frame: --samples wins (said), and the
// settings the predictor does not model are refused (the paper's weights are biased against the every-texel sum;
// --temporal averages frames the pilot does not).
static bn_result target_check(void)
{
    if (cli_given(&rsm_opt.samples))
        log_info("render: --samples %s given: it wins over --target-error (no sample count is chosen)", rsm_opt.samples);
    const char *bad = rsm_opt.weights == 1 ? "--weights paper" : cli_given(&rsm_opt.temporal) ? "--temporal" : NULL;
    if (bad && !cli_given(&rsm_opt.samples)) {
        log_error("render: --target-error under --method rsm predicts one frame of the normalised estimator (not with %s)", bad);
        return BN_EINPUT;
    }
    return BN_OK;
}

// --target-error E: the pilot (rsm_select.h) on the created renderer, then N and the filter it chooses (the filter
// only among what --filter allows), set on rr; the choice is reported with --verbose and kept for --json.
static bn_result choose_samples(render_job *job, rsm_renderer *rr, gpu_scene *gs, const gpu_environment *env)
{
    double E = job->opt->target_error;
    rsm_pilot p;
    bn_result r = rsm_pilot_run(job->ctx, rr, gs, env, &job->camera, &p);
    if (r) return r;
    int fc = !rsm_opt.filter ? -1 : rr->filter_on ? 1 : 0;
    bool full_res = !cli_given(&rsm_opt.lowres) && !cli_given(&rsm_opt.r_max); // --lowres and --rmax given are kept
    rsm_choice c;
    rsm_settings *s = &rr->settings;
    rsm_choose_model(&p, E, fc, full_res, s->rsm_size, s->lowres, &c);
    if ((r = rsm_configure(job->ctx, rr, c.samples, c.r_max > 0 ? c.r_max : s->r_max, s->paper_weights, s->rsm_size, c.lowres))) return r;
    rr->filter_on = c.filter;
    const rsm_pilot_part *q = &p.part[c.family < 3 ? c.family : 2];
    log_verbose("rsm: pilot: %u frames (%u rotations at N %u and %u%s, and of the reference estimate: N %u, F 1, r_max %g) in %.1f ms: "
                "mean indirect %.4g over %zu samples; noise variance %.4g at N %u, falling as N^-%.2f; bias^2 %.4g (sd %.2g)", p.frames,
                p.rotations, p.n0, p.n1, p.has_filter ? ", with and without the filter" : "", p.n_ref, RSM_PILOT_REF_RMAX, p.ms, p.mean,
                p.samples, q->var1, c.family == 2 ? p.n_ref : p.n1, q->alpha, q->bias2, q->bias2_sd);
    if (!(p.mean > 0)) {
        log_info("render: --target-error %g: the pilot saw no indirect light: %u samples", E, c.samples);
    } else if (c.samples == 0) {
        log_verbose("--target-error %g: every texel at F 1 (the reference; no sampled model is predicted to meet it), cost %.0f texels "
                    "per pixel", E, c.cost);
    } else {
        log_verbose("--target-error %g: N %u, filter %s, F %u, r_max %g, predicted error %.4g (sd %.2g; one image's spread %.2g), cost %.1f "
                    "texels per pixel", E, c.samples, c.filter ? "atrous" : "none", c.lowres, s->r_max, c.predicted, c.predicted_sd, c.draw_sd,
                    c.cost);
        if (!c.met)
            log_warn("render: --target-error %g not reached: the least predicted error with the options given is %.4g (N %u); without "
                     "--lowres, --rmax and --filter atrous the selector can go to full resolution", E, c.predicted, c.samples);
    }
    job->model = (render_model){.chosen = true, .predicted = c.samples ? c.predicted : 0, .met = c.met, .rsm_samples = c.samples,
                                .rsm_filter = c.filter, .rsm_lowres = c.lowres, .rsm_r_max = s->r_max, .rsm_pilot_ms = p.ms, .rsm_predicted_sd = c.predicted_sd, .rsm_draw_sd = c.draw_sd};
    return BN_OK;
}

// The PRT options apply to the environment light only: with a map and --env-light prt; --env-light needs a map.
static bn_result rsm_check(const render_job *job)
{
    uint32_t samples, filter, passes, vis, vis_steps;
    if (cli_given(&job->opt->brdf) && job->opt->brdf == RENDER_BRDF_GLOSSY) {
        log_error("render: --brdf glossy applies to --method path only (--method rsm: lambert or gltf)");
        return BN_EINPUT;
    }
    bn_result r = parse_samples(&samples);
    if (r || (r = parse_filter(&filter, &passes)) || (r = parse_visibility(&vis, &vis_steps))) return r;
    if (cli_given(&rsm_opt.temporal_relax) && !cli_given(&rsm_opt.temporal)) {
        log_error("render: --temporal-relax applies only with --temporal");
        return BN_EINPUT;
    }
    if (cli_given(&rsm_opt.temporal) && samples == 0) {
        log_error("render: --temporal does not apply with --samples all (every texel is exact: there is no noise to accumulate)");
        return BN_EINPUT;
    }
    if (job->opt->target_error > 0 && (r = target_check())) return r;
    if (job->env && rsm_opt.env_light == 0) return render_prt_check_options(job);
    if (!job->env && cli_given(&rsm_opt.env_light)) {
        log_error("render: --env-light applies to --method rsm only with an environment map (this render has none)");
        return BN_EINPUT;
    }
    const char *given = render_prt_given_option();
    if (given) {
        log_error("render: --%s applies to --method rsm only with an environment map and --env-light prt (this render has %s)",
                  given, job->env ? "--env-light sh" : "no environment map");
        return BN_EINPUT;
    }
    return BN_OK;
}

// The frames of one render: one, or with --temporal F, F frames with the pattern's seed of each frame, every frame
// accumulated by the temporal pass (the camera is static: the history is reprojected onto itself). The timings and
// wall_ms are the last frame's.
static bn_result render_frames(render_job *job, rsm_renderer *rr, gpu_scene *gs, const gpu_environment *env, rsm_temporal *tp,
                               uint32_t frames)
{
    for (uint32_t f = 0; f < (tp ? frames : 1); f++) {
        VkCommandBuffer cmd = gpu_cmd_begin(job->ctx, "render.rsm");
        rsm_frame_begin(job->ctx, rr, cmd);
        if (tp) rsm_temporal_frame_begin(tp, rr);
        rsm_record(job->ctx, cmd, rr, gs, env, &job->camera);
        if (tp) rsm_temporal_record(job->ctx, cmd, tp, rr, &job->camera);
        bn_result r = gpu_cmd_submit_wait(job->ctx, cmd, &job->wall_ms);
        if (r) return r;
        rsm_collect(job->ctx, rr);
    }
    return BN_OK;
}

static bn_result render_rsm(render_job *job)
{
    gpu_context *ctx = job->ctx;
    const render_options *o = job->opt;
    uint32_t samples, filter, passes, vis, vis_steps;
    bn_result r = parse_samples(&samples);
    if (r || (r = parse_filter(&filter, &passes)) || (r = parse_visibility(&vis, &vis_steps))) return r;
    static const uint32_t patterns[] = {RSM_PATTERN_INTERLEAVED, RSM_PATTERN_FIXED, RSM_PATTERN_HASH};
    static const uint32_t samplings[] = {RSM_SAMPLING_PATTERN, RSM_SAMPLING_FLUX};
    gpu_scene gs;
    gpu_environment env, rest;
    rsm_renderer rr;
    rsm_temporal tp;
    bool temporal = cli_given(&rsm_opt.temporal);
    memset(&rr, 0, sizeof rr);
    memset(&tp, 0, sizeof tp);
    memset(&rest, 0, sizeof rest);
    // --sun auto: the map's sources join the scene's lights (direct light with shadow maps and an RSM bounce each), the
    // remainder is the environment light (PRT's or the SH ambient), the whole map the background.
    scene lit;
    scene_light *lights = NULL;
    if (job->sun && (r = render_sun_scene(job, true, &lit, &lights))) return r;
    if ((r = gpu_scene_create(ctx, job->sun ? &lit : job->scene, &gs))) {
        free(lights);
        return r;
    }
    if ((r = gpu_environment_create(ctx, job->env, (float)o->env_scale, &env))) {
        gpu_scene_destroy(ctx, &gs);
        free(lights);
        return r;
    }
    gpu_environment_rotate(&env, job->env_rotation);
    // With an environment map and --env-light prt, PRT's shadowed environment light replaces the raster renderer's
    // unshadowed SH irradiance (issue 6: "PRT environment lighting adds to it").
    bool prt_env = job->env && rsm_opt.env_light == 0;
    if (job->sun && !prt_env && (r = render_sun_ambient(job, job->env_remainder, &env))) goto done;
    if (job->sun && prt_env && (r = gpu_environment_create(ctx, job->env_remainder, (float)o->env_scale, &rest))) goto done;
    if (rest.present) gpu_environment_rotate(&rest, job->env_rotation);
    rsm_settings rs = {.width = job->camera.width, .height = job->camera.height, .rsm_size = (uint32_t)rsm_opt.rsm_size,
                       .samples = samples, .r_max = (float)rsm_opt.r_max, .indirect_scale = (float)rsm_opt.indirect_scale,
                       .lowres = (uint32_t)rsm_opt.lowres, .paper_weights = rsm_opt.weights == 1, .rotate = rsm_opt.rotate,
                       .pattern = patterns[rsm_opt.pattern],
                       .sampling = cli_given(&rsm_opt.sampling) ? samplings[rsm_opt.sampling] : RSM_SAMPLING_DEFAULT, .filter = filter, .filter_passes = passes, .store_indirect = rsm_opt.aov,
                       .visibility = vis, .vis_steps = vis_steps,
                       .direct = {.shadow_size = (uint32_t)o->shadow_size, .pcf_radius = (int)o->pcf_radius,
                                  .no_shadows = o->no_shadows, .no_ambient = prt_env, .gltf = rsm_gltf(job)}};
    bool target = o->target_error > 0 && !cli_given(&rsm_opt.samples);
    rs.store_indirect |= temporal || target; // the temporal pass and the pilot read the frame's indirect layer
    // --brdf gltf with the SH environment light: raster's split-sum specular too (not with --sun auto, whose map would
    // count the sun twice: there the specular environment term stays black, docs/rsm.md).
    if ((r = rsm_create(ctx, &gs, &rs, &rr)) || (!prt_env && !job->sun && (r = raster_prepare_ibl(ctx, &rr.direct, &env)))) goto done;
    log_verbose("rsm: receivers %s%s", rs.direct.gltf ? "gltf" : "lambert", cli_given(&o->brdf) ? "" : " (default for this scene)");
    if (target && (r = choose_samples(job, &rr, &gs, &env))) goto done;
    if (temporal && (r = rsm_temporal_create(ctx, &(rsm_temporal_desc){.name = "render.temporal", .width = rs.width, .height = rs.height,
                                                                         .filter_m0 = rsm_opt.temporal_relax > 0 ? (float)rsm_opt.temporal_relax : -1.0f},
                                                &tp)))
        goto done;
    if ((r = render_frames(job, &rr, &gs, &env, temporal ? &tp : NULL, (uint32_t)rsm_opt.temporal))) goto done;
    for (int i = 0; i < RASTER_SCOPE_COUNT; i++) {
        job->scope_names[job->scope_count] = raster_scope_names[i];
        job->scope_ms[job->scope_count++] = gpu_timer_ms(&rr.direct.timer, i);
    }
    for (int i = 0; i < RSM_SCOPE_COUNT; i++) {
        job->scope_names[job->scope_count] = rsm_scope_names[i];
        job->scope_ms[job->scope_count++] = gpu_timer_ms(&rr.timer, i);
    }
    if (rr.light_count)
        log_verbose("rsm: %u light%s, RSM %ux%u x %u layers, %u samples (0 = all texels), r_max %g, lowres %u: %.2f%% of the pixels "
                    "gathered at full resolution; visibility %s, %u steps", rr.rsm_lights, rr.rsm_lights == 1 ? "" : "s", rr.settings.rsm_size,
                    rr.settings.rsm_size, rr.light_count, rr.settings.samples, rr.settings.r_max, rr.settings.lowres, 100.0 * rr.recomputed_fraction,
                    (const char *const[]){"default", "none", "rsm", "screen", "both"}[rr.settings.visibility], rr.settings.vis_steps);
    else
        log_warn("%s: no punctual light: no indirect light", job->scene->name);
    if ((r = image_alloc(&job->out, rs.width, rs.height, "render"))) goto done;
    if ((r = gpu_image_readback(ctx, temporal ? &tp.out : &rr.hdr, 0, job->out.px, (size_t)rs.width * rs.height * 16))) goto done;
    if (rsm_opt.aov && !(r = add_aov(job, "direct", &rr.direct.hdr))) r = add_aov(job, "indirect", temporal ? &tp.indirect : &rr.indirect);
    if (!r && prt_env) r = add_environment(job, &gs, rest.present ? &rest : &env);
done:
    if (temporal) rsm_temporal_destroy(ctx, &tp);
    rsm_destroy(ctx, &rr);
    if (rest.present) gpu_environment_destroy(ctx, &rest);
    gpu_environment_destroy(ctx, &env);
    gpu_scene_destroy(ctx, &gs);
    free(lights);
    return r;
}

const render_method render_method_rsm = {
    .name = "rsm",
    .summary = "the raster renderer plus one bounce of indirect light from reflective shadow maps (diffuse reflectors; "
               "glossy receivers with --brdf gltf)",
    .run = render_rsm,
    .check = rsm_check,
    .options = rsm_options,
    .reset = rsm_reset,
};
