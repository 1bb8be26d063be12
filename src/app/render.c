#include "app/render.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "sh/sh.h"

// The methods, listed once: --method choices, dispatch and the option groups of --help come from this list.
#define RENDER_METHODS(X) X(raster) X(rsm) X(path) X(prt)
#define X_PTR(name) &render_method_##name,
static const render_method *const methods[] = {RENDER_METHODS(X_PTR)};
#undef X_PTR
#define METHOD_COUNT (int)(sizeof methods / sizeof *methods)
static const char *method_names[METHOD_COUNT + 1];
static const cli_option *method_options[METHOD_COUNT + 1];
static const char *method_titles[METHOD_COUNT + 1];
static char method_title_buf[METHOD_COUNT][64];

static render_options opt;
static int method;
static const char *const sun_choices[] = {"off", "auto", NULL};
const char *const render_brdf_names[] = {"lambert", "glossy", "gltf", NULL};
static const cli_option render_opts[] = {
    {"method", "M", "rendering method", OPT_CHOICE, &method, 0, 0, method_names},
    {"out", "FILE.exr", "output image (default render.exr); a PNG preview is written next to it", OPT_STRING, &opt.out},
    {"size", "WxH", "image size (default 640x360)", OPT_SIZE, opt.size, 1, 16384},
    {"env", "MAP", "environment: .exr/.hdr lat-long file, or white[:V], constant:R,G,B, sky[:...], studio[:...], none "
                   "(default: the scene's own; studio for a scene nothing lights; none = no environment)", OPT_STRING, &opt.env},
    {"env-scale", "K", "multiply the environment's radiance by K (default 1)", OPT_FLOAT, &opt.env_scale, 0, 1e9},
    {"rotate", "YAW,PITCH,ROLL", "rotate the environment, degrees: roll about +Z, then pitch about +X, then yaw about +Y", OPT_FLOAT3, opt.rotate},
    {"camera", "N", "use the scene's camera N (default: its first, or a view fitted to the scene)", OPT_INT, &opt.camera, 0, 1e6},
    {"exposure", "EV", "exposure of the PNG preview in stops (default 0)", OPT_FLOAT, &opt.exposure, -30, 30},
    {"half", NULL, "write half-float EXR (default float)", OPT_FLAG, &opt.half},
    {"shadow-size", "N", "shadow map texels per side (default 1024)", OPT_INT, &opt.shadow_size, 16, 16384, .scope = "raster rsm"},
    {"pcf", "R", "shadow filter radius in texels: (2R+1)^2 taps (default 1)", OPT_INT, &opt.pcf_radius, 0, 8, .scope = "raster rsm"},
    {"no-shadows", NULL, "direct light without shadows", OPT_FLAG, &opt.no_shadows, .scope = "raster rsm"},
    {"sun", "auto|off", "auto: take the map's compact bright sources (sun, small lights) out as shadow-mapped directional "
     "lights and light the scene with the remainder (default off; docs/prt.md)", OPT_CHOICE, &opt.sun, 0, 0, sun_choices,
     .scope = "raster rsm prt"},
    {"target-error", "E", "pick the model for a relative RMS error of at most E over the pixels that see geometry, "
     "1e-4 .. 1, e.g. 0.02 (docs/metrics.md, docs/model-selection.md): path: samples in rounds up to --spp; prt: the "
     "SH order (an explicit --order wins); rsm: the samples N and the filter for the indirect layer's error against "
     "every texel (an explicit --samples wins); prt's default without --order: 0.02", OPT_FLOAT, &opt.target_error, 1e-4, 1,
     .scope = "path prt rsm"},
    {"brdf", "B", "lambert (base colour / pi), glossy (path only: scene/brdf.h, Lambert + normalised Phong from metallic and "
     "roughness, the BRDF of PRT's glossy transport) or gltf (the glTF 2.0 metallic-roughness BRDF: GGX, Smith, Schlick; "
     "shaders/brdf_gltf.h; raster: split-sum environment light, docs/raster.md; rsm: glossy receivers of diffuse "
     "reflectors, docs/rsm.md). Default (path, raster and rsm): gltf "
     "when a material is metallic or not fully rough or has a metallic-roughness texture, else lambert; prt: gltf with "
     "--transport glossy bakes the glTF BRDF's transport (docs/prt.md)", OPT_CHOICE, &opt.brdf,
     0, 0, render_brdf_names, .scope = "path raster prt rsm"},
    {"reference", "REF.exr", "a --method path render of the same scene, camera and size: report the achieved error against "
     "it (docs/metrics.md) with --verbose and --json", OPT_STRING, &opt.reference},
    {"json", NULL, "print one JSON object: the model chosen, its predicted error, its cost and the achieved error", OPT_FLAG, &opt.json},
    {NULL},
};

static cli_command render_cmd = {
    .name = "render",
    .usage = "[SCENE]",
    .summary = "render a scene offscreen to an EXR and a PNG preview",
    .details = "SCENE is a .gltf/.glb file or a built-in scene name (see bounce scenes); none = the default scene.\n"
               "Every method uses the same camera, pixel-centre sampling and units, so images subtract pixel by pixel.",
    .options = render_opts,
    .max_positional = 1,
    .more_options = method_options,
    .more_titles = method_titles,
    .variant = &render_opts[0],
};

bn_result render_frame_finish(render_job *job, VkCommandBuffer cmd, gpu_timer *timer, const char *const *scope_names,
                              int scope_count, gpu_image *hdr, image *out)
{
    gpu_context *ctx = job->ctx;
    double ms;
    bn_result r = gpu_cmd_submit_wait(ctx, cmd, &ms);
    if (r) return r;
    job->wall_ms += ms;
    gpu_timer_collect(ctx, timer);
    int room = (int)(sizeof job->scope_names / sizeof *job->scope_names);
    for (int i = 0; i < scope_count && job->scope_count < room; i++) {
        job->scope_names[job->scope_count] = scope_names[i];
        job->scope_ms[job->scope_count++] = gpu_timer_ms(timer, (uint32_t)i);
    }
    uint32_t w = job->camera.width, h = job->camera.height;
    if ((r = image_alloc(out, w, h, "render"))) return r;
    return gpu_image_readback(ctx, hdr, 0, out->px, (size_t)w * h * 16);
}

// After a successful run: timings (--verbose), the non-finite count, the achieved error (--reference), the
// outputs, and the JSON object (--json).
static bn_result render_finish(render_job *job, double total_ms, const image *ref, const float *ref_variance)
{
    if (log_is_verbose()) {
        for (int i = 0; i < job->scope_count; i++) log_verbose("gpu %-24s %9.3f ms", job->scope_names[i], job->scope_ms[i]);
        log_verbose("wall: submit %.3f ms, %s total %.3f ms", job->wall_ms, method_names[method], total_ms);
    }
    uint32_t bad = 0;
    for (size_t i = 0; i < (size_t)job->out.width * job->out.height * 4; i++) bad += !isfinite(job->out.px[i]);
    if (bad) log_warn("render: %u non-finite values in the output (shown magenta in the PNG)", bad);
    render_negative neg;
    render_negative_stats(&job->out, &neg);
    if (neg.pixels)
        log_verbose("render: %llu pixels with a negative channel (lowest %.4g, mean %.4g): ringing; --window auto lifts it",
                    (unsigned long long)neg.pixels, neg.minimum, neg.mean);
    double achieved = NAN, sigma = NAN;
    bn_result r = ref->px ? render_achieved_error(job, ref, ref_variance, &achieved, &sigma) : BN_OK;
    if (!r) r = app_write_outputs(opt.out, &job->out, job->aovs, job->aov_count, opt.half, (float)opt.exposure);
    if (!r && opt.json) render_report_json(job, method_names[method], total_ms, achieved, sigma);
    return r;
}

// prt's default target (RENDER_PRT_DEFAULT_TARGET): no --target-error, no --order, the SH basis and a diffuse
// transport, and a map (without one PRT has no light to predict: the fixed order renders the same black frame).
static void take_default_target(const render_job *job)
{
    if (methods[method] != &render_method_prt || cli_given(&opt.target_error) || !job->env || !render_prt_takes_default()) return;
    opt.target_error = RENDER_PRT_DEFAULT_TARGET;
    opt.target_default = true;
}

int cmd_render(int argc, char **argv)
{
    memset(&opt, 0, sizeof opt);
    opt.size[0] = 640, opt.size[1] = 360;
    opt.env_scale = 1.0;
    opt.camera = -1;
    opt.shadow_size = 1024;
    opt.pcf_radius = 1;
    opt.sun = 0;
    opt.out = "render.exr";
    method = 0;
    int groups = 0;
    for (int i = 0; i < METHOD_COUNT; i++) {
        method_names[i] = methods[i]->name;
        if (methods[i]->reset) methods[i]->reset();
        if (methods[i]->options) {
            snprintf(method_title_buf[groups], sizeof method_title_buf[groups], "--method %s", methods[i]->name);
            method_titles[groups] = method_title_buf[groups];
            method_options[groups++] = methods[i]->options;
        }
    }
    method_names[METHOD_COUNT] = NULL;
    method_options[groups] = NULL;
    const char *pos[1];
    int npos;
    int pr = cli_parse(&render_cmd, argc, argv, pos, &npos);
    if (pr) return pr == 1 ? EXIT_OK : EXIT_USAGE;

    // Inputs first (a missing scene is reported as missing, whatever exists at --out), then the method's own checks,
    // then the outputs, all before the GPU starts.
    scene s;
    bn_result r = app_open_scene(npos ? pos[0] : NULL, &s);
    if (r) return exit_code(r);
    image env;
    char spec[512];
    if ((r = app_open_env(&s, opt.env, 1024, &env, spec, sizeof spec))) {
        scene_free(&s);
        return exit_code(r);
    }
    render_job job = {.scene = &s, .env = env.px ? &env : NULL, .env_spec = spec, .opt = &opt};
    sh_rotation_matrix_euler_deg(opt.rotate[0], opt.rotate[1], opt.rotate[2], job.env_rotation);
    image remainder = {0};
    env_decomposition dec;
    if (opt.sun && !job.env) {
        log_error("render: --sun auto takes its sources from an environment map (this render has none)");
        image_free(&env);
        scene_free(&s);
        return EXIT_USAGE;
    }
    const char *inputs[] = {npos ? pos[0] : NULL, spec};
    if ((r = camera_from_scene(&s, (int)opt.camera, opt.size[0], opt.size[1], &job.camera)) ||
        (methods[method]->check && (r = methods[method]->check(&job))) || (r = app_check_outputs(opt.out, inputs, 2))) {
        image_free(&remainder);
        image_free(&env);
        scene_free(&s);
        return exit_code(r);
    }
    take_default_target(&job);
    image ref = {0};
    float *ref_variance = NULL;
    if (opt.reference && (r = render_reference_load(opt.reference, job.camera.width, job.camera.height, &ref, &ref_variance))) {
        image_free(&env);
        scene_free(&s);
        return exit_code(r);
    }
    // --target-error under prt with a map and no --sun: the selector may take the sources out (render_prt.c).
    bool sun_try = !opt.sun && opt.target_error > 0 && methods[method] == &render_method_prt && job.env && !cli_given(&opt.sun);
    if ((opt.sun || sun_try) && !(r = render_sun_prepare(&job, &remainder, &dec)) && (opt.sun || dec.count))
        job.sun = &dec, job.env_remainder = &remainder, job.sun_by_target = sun_try;
    gpu_context ctx;
    if (r || (r = app_gpu_init(&ctx, false, NULL, 0))) {
        image_free(&ref);
        free(ref_variance);
        image_free(&remainder);
        image_free(&env);
        scene_free(&s);
        return exit_code(r);
    }
    job.ctx = &ctx;
    double t0 = time_now_s();
    r = methods[method]->run(&job);
    if (!r) r = render_finish(&job, 1e3 * (time_now_s() - t0), &ref, ref_variance);
    image_free(&job.out);
    for (int i = 0; i < job.aov_count; i++) free(job.aov_storage[i]);
    image_free(&ref);
    free(ref_variance);
    image_free(&remainder);
    image_free(&env);
    int code = app_gpu_finish(&ctx, exit_code(r));
    scene_free(&s);
    return code;
}
