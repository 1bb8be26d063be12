// Suite "rsm_vis": the cost of --visibility (docs/rsm.md "Indirect visibility"). For each built-in box, the gather
// stage's wall time per submit at the defaults without visibility (A) and with the march (B: mode both at K = 2, 3,
// 4, 8; rsm and screen at K = 4), the two submitted alternately (A, B, A, B ...) so that both see the same load: medians
// and the ratio of medians B / A (the budget: 2x). The accuracy against the path tracer is measured by
// tests/test_rsm_path.c (a path-traced reference per row would cost minutes here). Nothing is asserted.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "harness.h"
#include "image/envmap.h"
#include "passes/camera.h"
#include "support/rsm_eval.h"

typedef struct vis_bed {
    scene s;
    gpu_scene gs;
    gpu_environment env;
    image env_img;
    render_camera cam;
} vis_bed;

static void vis_bed_finish(bench *b, vis_bed *t)
{
    if (t->gs.src) gpu_scene_destroy(b->ctx, &t->gs);
    gpu_environment_destroy(b->ctx, &t->env);
    image_free(&t->env_img);
    scene_free(&t->s);
}

static bn_result vis_bed_init(bench *b, const char *name, vis_bed *t)
{
    memset(t, 0, sizeof *t);
    bn_result r;
    if ((r = scene_builtin(name, &t->s))) return r;
    if (t->s.environment[0] && (r = envmap_open(t->s.environment, 256, &t->env_img))) goto fail;
    if ((r = camera_from_scene(&t->s, -1, b->width, b->height, &t->cam)) || (r = gpu_scene_create(b->ctx, &t->s, &t->gs)) ||
        (r = gpu_environment_create(b->ctx, t->env_img.px ? &t->env_img : NULL, 1.0f, &t->env)))
        goto fail;
    return BN_OK;
fail:
    vis_bed_finish(b, t);
    return r;
}

// One row: the defaults (A) against the defaults with visibility mode `vis` at K steps (B), gathers alternated.
static void vis_row(bench *b, vis_bed *t, const char *scene, uint32_t vis, uint32_t steps)
{
    static const char *const names[] = {"default", "none", "rsm", "screen", "both"};
    gpu_context *ctx = b->ctx;
    rsm_settings set[2];
    for (int w = 0; w < 2; w++)
        set[w] = (rsm_settings){.width = b->width, .height = b->height, .rsm_size = b->smoke ? 64 : 0, .indirect_scale = 1,
                                .samples = b->smoke ? 16 : RSM_DEFAULT_SAMPLES, .visibility = w ? vis : RSM_VISIBILITY_NONE,
                                .vis_steps = steps, .direct = {.shadow_size = b->smoke ? 256 : 1024, .pcf_radius = 1}};
    rsm_renderer r[2];
    int made = 0;
    bool ok = true;
    for (; made < 2 && ok; made++) {
        rsm_frame f;
        ok = !bench_fault("rsm_vis.time_ratio") && !rsm_create(ctx, &t->gs, &set[made], &r[made]);
        if (!ok) break;
        ok = !rsm_frame_render(ctx, &r[made], &t->gs, &t->env, &t->cam, &f);
        rsm_frame_free(&f);
    }
    int frames = 2 * b->frames, n = 0;
    double *wall[2] = {calloc((size_t)frames + 2, sizeof(double)), calloc((size_t)frames + 2, sizeof(double))};
    for (int k = 0; ok && wall[0] && wall[1] && k < 2 * (frames + 1); k++) {
        int w = k & 1;
        VkCommandBuffer cmd = gpu_cmd_begin(ctx, "bench.rsm_vis.ratio");
        rsm_frame_begin(ctx, &r[w], cmd);
        rsm_record_gather(ctx, cmd, &r[w], &t->cam);
        double ms;
        if (gpu_cmd_submit_wait(ctx, cmd, &ms)) ok = false;
        rsm_collect(ctx, &r[w]);
        if (k >= 2) wall[w][(k - 2) / 2] = ms, n = w ? (k - 2) / 2 + 1 : n; // the first of each is warm-up
    }
    bench_begin(b, "rsm_vis.time_ratio");
    bench_param_str(b, "scene", scene);
    bench_param_str(b, "visibility", names[vis]);
    bench_param_num(b, "steps", steps);
    if (!ok || n < frames) bench_failed(b, "a frame or a gather submit failed");
    bench_stats st[2];
    for (int w = 0; w < 2; w++) {
        bench_samples(b, w ? "vis_gather_wall_ms" : "none_gather_wall_ms", wall[w], ok ? n : 0);
        bench_stats_of(wall[w], ok ? n : 0, &st[w]);
    }
    json_knumber(b->json, "ratio_of_medians", ok ? st[1].median / st[0].median : NAN);
    bench_end(b);
    if (ok)
        printf("  %-12s gather, alternated (%d each): none %.2f ms (min %.2f), %s:%u %.2f ms (min %.2f): %.2fx (min %.2fx)\n", scene, n,
               st[0].median, st[0].min, names[vis], steps, st[1].median, st[1].min, st[1].median / st[0].median, st[1].min / st[0].min);
    free(wall[0]), free(wall[1]);
    for (int i = 0; i < made && i < 2; i++) rsm_destroy(ctx, &r[i]);
}

void bench_suite_rsm_vis(bench *b)
{
    static const char *const scenes[] = {"cornell", "cornell-open"};
    for (int i = 0; i < (b->smoke ? 1 : 2); i++) {
        vis_bed t;
        if (vis_bed_init(b, scenes[i], &t)) {
            bench_begin(b, "rsm_vis.time_ratio");
            bench_param_str(b, "scene", scenes[i]);
            bench_failed(b, "the scene did not load");
            json_key(b->json, "ratio_of_medians");
            json_null(b->json);
            bench_end(b);
            continue;
        }
        vis_row(b, &t, scenes[i], RSM_VISIBILITY_BOTH, 4);
        if (!b->smoke) {
            vis_row(b, &t, scenes[i], RSM_VISIBILITY_BOTH, 2);
            vis_row(b, &t, scenes[i], RSM_VISIBILITY_BOTH, 3);
            vis_row(b, &t, scenes[i], RSM_VISIBILITY_BOTH, 8);
            vis_row(b, &t, scenes[i], RSM_VISIBILITY_RSM, 4);
            vis_row(b, &t, scenes[i], RSM_VISIBILITY_SCREEN, 4);
        }
        vis_bed_finish(b, &t);
    }
}
