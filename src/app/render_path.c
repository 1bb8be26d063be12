// --method path: the Monte Carlo reference (passes/path.h, docs/path.md). Writes the mean radiance and an EXR
// layer "variance" (variance.R/G/B: the estimated variance of each pixel's mean, s^2 / n). With --target-error E it
// renders in rounds until the variance says the relative RMS error over the covered pixels is <= E
// (passes/path_target.h, docs/model-selection.md).
#include <stdlib.h>
#include <string.h>

#include "app/render.h"
#include "core/util.h"
#include "passes/path.h"
#include "passes/path_target.h"
#include "passes/raster.h"

static struct {
    long spp, seed;             // spp 0: not given (64, or PATH_TARGET_DEFAULT_CAP with --target-error)
    const char *bounces;
    bool jitter;
    int strategy, diagnostic;
} path_opt;

#define PATH_DEFAULT_SPP 64
#define PATH_TARGET_DEFAULT_CAP 4096

static const cli_option path_options[] = {
    {"spp", "N", "samples per pixel (default 64; the variance layer needs N >= 2); with --target-error the most samples "
                 "per pixel (default 4096)", OPT_INT, &path_opt.spp, 1, 1 << 24, .scope = "path"},
    {"bounces", "B", "indirect bounces: 0 = direct light with shadows only, B = at most B, inf or -1 = unlimited "
                     "with Russian roulette (default inf)", OPT_STRING, &path_opt.bounces, .scope = "path"},
    {"seed", "S", "random seed (default 0): the same command and seed give the same image bit for bit", OPT_INT,
     &path_opt.seed, 0, 9007199254740991.0, .scope = "path"},
    {"jitter", NULL, "sample uniformly over each pixel (a box filter) instead of at its centre like the raster methods",
     OPT_FLAG, &path_opt.jitter, .scope = "path"},
    {"strategy", "S", "how emitters and the environment are reached: mis (light and BSDF sampling, power heuristic; "
                      "default), light, bsdf", OPT_CHOICE, &path_opt.strategy, 0, 0, path_strategy_names, .scope = "path"},
    {"diagnostic", "D", "none (default) or rsm: one bounce of the punctual lights from directly lit surfaces with "
                        "the visibility of the indirect segment ignored, indirect radiance only (what RSM approximates)",
     OPT_CHOICE, &path_opt.diagnostic, 0, 0, path_mode_names, .scope = "path"},
    {NULL},
};

static void path_reset(void)
{
    memset(&path_opt, 0, sizeof path_opt);
    path_opt.bounces = "inf";
}

// "inf", "-1" or 0 .. PATH_MAX_BOUNCES.
static bn_result parse_bounces(const char *s, int *out)
{
    long v;
    if (!strcmp(s, "inf") || !strcmp(s, "-1")) {
        *out = PATH_BOUNCES_INFINITE;
        return BN_OK;
    }
    if (!parse_int(s, 0, PATH_MAX_BOUNCES, &v)) {
        log_error("--bounces %s: expected 0 .. %d, inf or -1", s, PATH_MAX_BOUNCES);
        return BN_EINPUT;
    }
    *out = (int)v;
    return BN_OK;
}

static bn_result path_check(const render_job *job)
{
    int bounces;
    bn_result r = parse_bounces(path_opt.bounces, &bounces);
    if (!r && path_opt.diagnostic == PATH_MODE_RSM_DIAGNOSTIC && cli_given(&job->opt->brdf) && job->opt->brdf != RENDER_BRDF_LAMBERT) {
        log_error("render: --brdf %s does not apply to --diagnostic rsm (always Lambertian; --brdf lambert or none)",
                  render_brdf_names[job->opt->brdf]);
        return BN_EINPUT;
    }
    if (!r && job->opt->target_error > 0 && path_opt.spp == 1) {
        log_error("render: --target-error needs --spp >= 2 (the variance of the mean needs two samples)");
        return BN_EINPUT;
    }
    return r;
}

// --target-error: rounds until the predictor says the target is met, or the cap (stderr says which).
static bn_result render_path_to_target(render_job *job, path_tracer *pt, uint32_t cap)
{
    uint8_t *mask;
    size_t covered;
    bn_result r = path_coverage_mask(job->scene, &job->camera, &mask, &covered);
    if (r) return r;
    if (!covered) {
        log_warn("path: no pixel sees geometry; --target-error is measured over every pixel");
        free(mask);
        mask = NULL;
    }
    path_target_result res;
    r = path_trace_to_target(job->ctx, pt, mask, job->opt->target_error, cap, &res);
    free(mask);
    if (r) return r;
    if (res.capped)
        log_warn("path: --target-error %g not reached: stopped at the cap of %u spp with a predicted error of %.4g (raise --spp)",
                 job->opt->target_error, cap, res.predicted);
    log_verbose("path: --target-error %g: %u spp in %u rounds, predicted relative RMS error %.4g over %zu covered pixels",
                job->opt->target_error, res.spp, res.rounds, res.predicted, covered);
    job->model = (render_model){.chosen = true, .predicted = res.predicted, .met = !res.capped, .spp = res.spp, .rounds = res.rounds};
    return BN_OK;
}

// The BRDF: --brdf when given, else raster's rule (raster_scene_wants_gltf: gltf as soon as one material is not the
// Lambertian special case), so that both methods agree on a glTF file by default. The RSM diagnostic is Lambertian.
static int path_brdf(const render_job *job)
{
    if (cli_given(&job->opt->brdf)) return job->opt->brdf;
    if (path_opt.diagnostic == PATH_MODE_RSM_DIAGNOSTIC) return RENDER_BRDF_LAMBERT;
    return raster_scene_wants_gltf(job->scene) ? RENDER_BRDF_GLTF : RENDER_BRDF_LAMBERT;
}

static bn_result render_path(render_job *job)
{
    gpu_context *ctx = job->ctx;
    int brdf = path_brdf(job);
    path_settings set = {.seed = (uint64_t)path_opt.seed, .jitter = path_opt.jitter, .strategy = (path_strategy)path_opt.strategy,
                         .mode = (path_mode)path_opt.diagnostic, .glossy = brdf == RENDER_BRDF_GLOSSY, .gltf = brdf == RENDER_BRDF_GLTF,
                         .env_scale = (float)job->opt->env_scale, .progress = true};
    log_verbose("path: brdf %s%s", render_brdf_names[brdf], cli_given(&job->opt->brdf) ? "" : " (default for this scene)");
    bn_result r = parse_bounces(path_opt.bounces, &set.bounces);
    if (r) return r;
    memcpy(set.env_rotation, job->env_rotation, sizeof set.env_rotation);
    path_tracer pt;
    if ((r = path_tracer_create(ctx, job->scene, job->env, &job->camera, &set, &pt))) return r;
    long spp = path_opt.spp ? path_opt.spp : job->opt->target_error > 0 ? PATH_TARGET_DEFAULT_CAP : PATH_DEFAULT_SPP;
    log_verbose("path: %u x %u, %ld spp%s, bounces %s, strategy %s, brdf %s%s, %u sampling-table triangles, bands of %u rows",
                pt.width, pt.height, spp, job->opt->target_error > 0 ? " at most" : "", path_opt.bounces, path_strategy_names[set.strategy], render_brdf_names[brdf],
                set.mode == PATH_MODE_RSM_DIAGNOSTIC ? ", RSM diagnostic" : "", pt.table_count, pt.band_rows);
    if (job->opt->target_error > 0) {
        if ((r = render_path_to_target(job, &pt, (uint32_t)spp))) goto done;
    } else if ((r = path_tracer_add_samples(ctx, &pt, (uint32_t)spp))) {
        goto done;
    }
    float *variance = NULL;
    if ((r = path_tracer_read(ctx, &pt, &job->out, pt.samples >= 2 ? &variance : NULL))) goto done;
    if (variance) {
        job->aov_storage[job->aov_count] = variance;
        job->aovs[job->aov_count++] = (exr_layer){.name = "variance", .channels = 3, .data = variance};
    } else {
        log_warn("path: one sample per pixel has no variance estimate; the variance layer is left out");
    }
    job->scope_names[job->scope_count] = path_scope_names[PATH_SCOPE_TRACE];
    job->scope_ms[job->scope_count++] = pt.gpu_ms;
    job->wall_ms = pt.wall_ms;
    job->model.spp = pt.samples;
    log_verbose("path: %u submissions, %u dispatches, %.1f M samples/s (wall)", pt.submits, pt.dispatches,
                1e-3 * (double)pt.width * pt.height * pt.samples / pt.wall_ms);
done:
    path_tracer_destroy(ctx, &pt);
    return r;
}

const render_method render_method_path = {
    .name = "path",
    .summary = "Monte Carlo path tracing (the reference): Lambert, glossy or glTF BRDF, emission, environment and punctual lights, MIS",
    .run = render_path,
    .check = path_check,
    .options = path_options,
    .reset = path_reset,
};
