// Suite "path": samples per second of the path tracer (passes/path.h) on the built-in scenes at a few resolutions,
// with unlimited bounces (Russian roulette) and with bounces 0 (direct light). A measured frame adds one sample per
// pixel (several dispatches over bands of rows, in submissions of about 250 ms); after the warm-up frames, the
// wall time per frame (submit to fence, summed over the frame's submissions) and the timestamps are recorded.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "core/util.h"
#include "harness.h"
#include "image/envmap.h"
#include "passes/path.h"

static void measure(bench *b, const scene *s, const image *env, const char *label, uint32_t w, uint32_t h, int bounces)
{
    gpu_context *ctx = b->ctx;
    render_camera cam;
    if (camera_from_scene(s, -1, w, h, &cam)) return;
    path_settings set = {.bounces = bounces, .env_scale = 1.0f, .seed = 1};
    path_tracer pt;
    if (path_tracer_create(ctx, s, env, &cam, &set, &pt)) return;
    int frames = b->frames < 8 ? b->frames : 8;
    double *wall = calloc((size_t)frames, sizeof *wall), *gpu = calloc((size_t)frames, sizeof *gpu);
    double *rate = calloc((size_t)frames, sizeof *rate);
    char what[160];
    snprintf(what, sizeof what, "path %s %ux%u bounces %s", label, w, h, bounces < 0 ? "inf" : "0");
    progress p;
    progress_begin(&p, what, (uint64_t)(b->warmup + frames));
    int n = 0;
    for (int f = 0; f < b->warmup + frames; f++) {
        double w0 = pt.wall_ms, g0 = pt.gpu_ms;
        if (path_tracer_add_samples(ctx, &pt, 1)) break;
        progress_update(&p, (uint64_t)f + 1);
        if (f < b->warmup) continue;
        wall[n] = pt.wall_ms - w0;
        gpu[n] = pt.gpu_ms - g0;
        rate[n] = (double)w * h / (1e-3 * wall[n]);
        n++;
    }
    progress_end(&p);
    bench_begin(b, "path.samples");
    bench_param_str(b, "scene", label);
    bench_param_num(b, "width", w);
    bench_param_num(b, "height", h);
    bench_param_num(b, "triangles", s->index_count / 3);
    bench_param_num(b, "lights", s->light_count);
    bench_param_num(b, "emitter_triangles", pt.table_count);
    bench_param_str(b, "environment", env ? s->environment : "");
    bench_param_str(b, "bounces", bounces < 0 ? "inf" : "0");
    bench_param_num(b, "band_rows", pt.band_rows);
    if (n < frames) bench_failed(b, "adding a sample failed"), n = 0;
    bench_samples(b, "samples_per_s", rate, n);
    bench_samples(b, "wall_ms_per_spp", wall, n);
    bench_samples(b, "gpu_ms_per_spp", gpu, n);
    bench_end(b);
    bench_stats st;
    bench_stats_of(rate, n, &st);
    printf("  %-14s %5ux%-5u bounces %-3s %8.3f M samples/s (median of %d frames of 1 spp)\n", label, w, h,
           bounces < 0 ? "inf" : "0", 1e-6 * st.median, n);
    free(wall);
    free(gpu);
    free(rate);
    path_tracer_destroy(ctx, &pt);
}

void bench_suite_path(bench *b)
{
    const char *builtins[] = {"cornell", "cornell-open", "prt-object"};
    uint32_t sizes[2][2] = {{b->width / 4, b->height / 4}, {b->width, b->height}};
    int nsizes = b->smoke ? 1 : 2;
    if (b->smoke) sizes[0][0] = b->width, sizes[0][1] = b->height;
    for (int i = 0; i < 3; i++) {
        scene s;
        if (scene_builtin(builtins[i], &s)) continue;
        image env = {0};
        if (s.environment[0] && envmap_open(s.environment, 512, &env)) {
            scene_free(&s);
            continue;
        }
        for (int k = 0; k < nsizes; k++)
            for (int bi = 0; bi < 2; bi++)
                measure(b, &s, env.px ? &env : NULL, builtins[i], sizes[k][0], sizes[k][1], bi ? 0 : PATH_BOUNCES_INFINITE);
        image_free(&env);
        scene_free(&s);
    }
}
