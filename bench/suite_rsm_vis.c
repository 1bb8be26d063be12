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
#include "rsm_timing.h"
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
    rsm_settings set[2];
    for (int w = 0; w < 2; w++)
        set[w] = (rsm_settings){.width = b->width, .height = b->height, .rsm_size = b->smoke ? 64 : 0, .indirect_scale = 1,
                                .samples = b->smoke ? 16 : RSM_DEFAULT_SAMPLES, .visibility = w ? vis : RSM_VISIBILITY_NONE,
                                .vis_steps = steps, .direct = {.shadow_size = b->smoke ? 256 : 1024, .pcf_radius = 1}};
    bench_begin(b, "rsm_vis.time_ratio");
    bench_param_str(b, "scene", scene);
    bench_param_str(b, "visibility", names[vis]);
    bench_param_num(b, "steps", steps);
    bench_stats st[2];
    int n = 0;
    bool ok;
    if (bench_fault("rsm_vis.time_ratio")) {
        bench_failed(b, "a frame or a gather submit failed");
        bench_stats_of(NULL, 0, &st[0]);
        bench_stats_write(b, "none_gather_wall_ms", &st[0]);
        bench_stats_write(b, "vis_gather_wall_ms", &st[0]);
        json_knumber(b->json, "ratio_of_medians", NAN);
        ok = false;
    } else {
        ok = bench_rsm_time_pair(b, &t->gs, &t->env, &t->cam, (const rsm_settings *const[2]){&set[0], &set[1]}, "bench.rsm_vis.ratio",
                                 (const char *const[2]){"none_gather_wall_ms", "vis_gather_wall_ms"}, st, &n);
    }
    bench_end(b);
    if (ok)
        printf("  %-12s gather, alternated (%d each): none %.2f ms (min %.2f), %s:%u %.2f ms (min %.2f): %.2fx (min %.2fx)\n", scene, n,
               st[0].median, st[0].min, names[vis], steps, st[1].median, st[1].min, st[1].median / st[0].median, st[1].min / st[0].min);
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
