// Suite "rsm_lights" (issue 14, "many lights"): the gather's cost against the number of lights with an RSM, 1..16,
// on the built-in Cornell box with its spot replaced by L spots in a ring under the ceiling, pointing down, with
// intensities 40 / (k + 1) cd (k = 0..L-1: unequal lights, so that spending samples by flux has something to do).
// Two ways to spend the gather's samples, each row with its error against the converged image (every texel, the
// same lights: rsm_indirect_rel_rms) next to its gather wall time per submit:
//   pattern  N = RSM_DEFAULT_SAMPLES per light: the cost grows with L;
//   flux     a budget of N samples in all: --sampling flux with N / L per light, of which the flux share is drawn over
//            all layers in proportion to each texel's flux (so a light gets samples by its flux, docs/rsm.md
//            "Importance sampling"), the rest the pattern.
// RSM 60^2 (32^2 in smoke runs): the converged image sums every texel of up to 16 layers at every pixel, and llvmpipe
// runs at most 65535 loop iterations per invocation (rsm_gather.comp): 16 x 60^2 = 57600 stays under it (at 128^2,
// 8 spots' sum came out 28 % low on 2026-12-25, 4 spots' exact). A point light takes six layers (RSM_MAX_LAYERS =
// 24: four of them), so the sweep uses spots. Nothing is asserted.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "harness.h"
#include "passes/camera.h"
#include "rsm_timing.h"
#include "scene/build.h"
#include "support/rsm_eval.h"

// The box with `count` spots; camera and GPU scene.
static bn_result lights_scene(bench *b, uint32_t count, scene *s, gpu_scene *gs, gpu_environment *env, render_camera *cam)
{
    bn_result r = scene_builtin("cornell", s);
    if (r) return r;
    scene_light *l = realloc(s->lights, count * sizeof *l);
    if (!l) {
        scene_free(s);
        return BN_EFAIL;
    }
    s->lights = l;
    float cx = 0.5f * (s->bounds_min[0] + s->bounds_max[0]), cz = 0.5f * (s->bounds_min[2] + s->bounds_max[2]);
    for (uint32_t k = 0; k < count; k++) {
        float a = 2.0f * (float)M_PI * (float)k / (float)count, rad = count > 1 ? 0.6f : 0.0f;
        l[k] = scene_light_spot("spot", v3(cx + rad * cosf(a), s->bounds_max[1] - 0.04f, cz + rad * sinf(a)), v3(0, -1, 0),
                                40.0f / (float)(k + 1), (float)(30 * M_PI / 180), (float)(55 * M_PI / 180), v3(1, 1, 1));
    }
    s->light_count = count;
    scene_update_derived(s);
    memset(gs, 0, sizeof *gs);
    if ((r = camera_from_scene(s, -1, b->width, b->height, cam)) || (r = gpu_scene_create(b->ctx, s, gs)) ||
        (r = gpu_environment_create(b->ctx, NULL, 1.0f, env))) {
        if (gs->src) gpu_scene_destroy(b->ctx, gs);
        scene_free(s);
    }
    return r;
}

static rsm_settings lights_settings(const bench *b, uint32_t samples, uint32_t sampling)
{
    return (rsm_settings){.width = b->width, .height = b->height, .rsm_size = b->smoke ? 32 : 60, .indirect_scale = 1,
                          .samples = samples, .sampling = sampling, .lowres = samples ? 0 : 1, .store_indirect = true,
                          .direct = {.shadow_size = b->smoke ? 256 : 1024, .pcf_radius = 1}};
}

// One row: its error against `converged` and its gather times.
static void lights_row(bench *b, uint32_t count, const char *how, rsm_settings rs, gpu_scene *gs, gpu_environment *env,
                       render_camera *cam, const rsm_frame *converged)
{
    gpu_context *ctx = b->ctx;
    rsm_renderer r;
    rsm_frame f = {0};
    bool ok = !bench_fault("rsm_lights.point") && !rsm_create(ctx, gs, &rs, &r);
    bool made = ok;
    ok = ok && !rsm_frame_render(ctx, &r, gs, env, cam, &f);
    double *wall = calloc((size_t)b->frames + 1, sizeof(double));
    int n = ok && wall ? bench_rsm_gather_times(ctx, &r, cam, "bench.rsm_lights.gather", b->warmup, b->frames, wall) : 0;
    bench_begin(b, "rsm_lights.point");
    bench_param_num(b, "lights", count);
    bench_param_str(b, "sampling", how);
    bench_param_num(b, "samples_per_light", rs.samples);
    bench_param_num(b, "layers", made ? r.light_count : NAN);
    if (!ok || n < b->frames) bench_failed(b, "a frame or a gather submit failed");
    double err = ok && converged ? rsm_indirect_rel_rms(&f, converged) : NAN;
    json_knumber(b->json, "rel_rms_vs_converged", err);
    bench_samples(b, "gather_wall_ms", wall, n);
    bench_stats st;
    bench_stats_of(wall, n, &st);
    bench_end(b);
    if (ok) printf("  %2u lights, %-7s N %4u/light: gather %.2f ms (min %.2f), rel. RMS vs converged %.3f\n", count, how, rs.samples,
                   st.median, st.min, err);
    free(wall);
    rsm_frame_free(&f);
    if (made) rsm_destroy(ctx, &r);
}

void bench_suite_rsm_lights(bench *b)
{
    static const uint32_t counts[] = {1, 2, 4, 8, 16};
    uint32_t N = b->smoke ? 32 : RSM_DEFAULT_SAMPLES;
    for (int i = 0; i < (b->smoke ? 2 : 5); i++) {
        uint32_t L = counts[i];
        scene s;
        gpu_scene gs;
        gpu_environment env;
        render_camera cam;
        if (lights_scene(b, L, &s, &gs, &env, &cam)) {
            bench_begin(b, "rsm_lights.point");
            bench_param_num(b, "lights", L);
            bench_failed(b, "the scene could not be made");
            json_knumber(b->json, "rel_rms_vs_converged", NAN);
            bench_end(b);
            continue;
        }
        rsm_renderer r;
        rsm_frame conv = {0};
        rsm_settings cs = lights_settings(b, 0, RSM_SAMPLING_PATTERN);
        bool have = !rsm_create(b->ctx, &gs, &cs, &r);
        if (have) {
            have = !rsm_frame_render(b->ctx, &r, &gs, &env, &cam, &conv);
            rsm_destroy(b->ctx, &r);
        }
        lights_row(b, L, "pattern", lights_settings(b, N, RSM_SAMPLING_PATTERN), &gs, &env, &cam, have ? &conv : NULL);
        uint32_t per = N / L > 1 ? N / L : 2;
        lights_row(b, L, "flux", lights_settings(b, per, RSM_SAMPLING_FLUX), &gs, &env, &cam, have ? &conv : NULL);
        rsm_frame_free(&conv);
        gpu_environment_destroy(b->ctx, &env);
        gpu_scene_destroy(b->ctx, &gs);
        scene_free(&s);
    }
}
