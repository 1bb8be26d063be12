#include "rsm_timing.h"

#include <math.h>
#include <stdlib.h>

#include "support/rsm_eval.h"

int bench_rsm_gather_times(gpu_context *ctx, rsm_renderer *r, const render_camera *cam, const char *label, int warmup, int frames,
                           double *out)
{
    int total = (warmup < 1 ? 1 : warmup) + frames, n = 0;
    for (int k = 0; k < total; k++) {
        VkCommandBuffer cmd = gpu_cmd_begin(ctx, label);
        rsm_frame_begin(ctx, r, cmd);
        rsm_record_gather(ctx, cmd, r, cam);
        double ms;
        if (gpu_cmd_submit_wait(ctx, cmd, &ms)) break;
        rsm_collect(ctx, r);
        if (k >= total - frames) out[n++] = ms;
    }
    return n;
}

bool bench_rsm_time_pair(bench *b, gpu_scene *gs, const gpu_environment *env, const render_camera *cam,
                         const rsm_settings *const set[2], const char *label, const char *const keys[2], bench_stats st[2], int *n)
{
    gpu_context *ctx = b->ctx;
    rsm_renderer r[2];
    int made = 0;
    bool ok = true;
    for (; made < 2 && ok; made++) {
        rsm_frame f;
        ok = !rsm_create(ctx, gs, set[made], &r[made]);
        if (!ok) break;
        ok = !rsm_frame_render(ctx, &r[made], gs, env, cam, &f);
        rsm_frame_free(&f);
    }
    int frames = 2 * b->frames;
    *n = 0;
    double *wall[2] = {calloc((size_t)frames + 2, sizeof(double)), calloc((size_t)frames + 2, sizeof(double))};
    for (int k = 0; ok && wall[0] && wall[1] && k < 2 * (frames + 1); k++) {
        int w = k & 1;
        VkCommandBuffer cmd = gpu_cmd_begin(ctx, label);
        rsm_frame_begin(ctx, &r[w], cmd);
        rsm_record_gather(ctx, cmd, &r[w], cam);
        double ms;
        if (gpu_cmd_submit_wait(ctx, cmd, &ms)) ok = false;
        rsm_collect(ctx, &r[w]);
        if (k >= 2) wall[w][(k - 2) / 2] = ms, *n = w ? (k - 2) / 2 + 1 : *n; // the first of each is warm-up
    }
    if (!ok || *n < frames) bench_failed(b, "a frame or a gather submit failed");
    ok = ok && *n >= frames;
    for (int w = 0; w < 2; w++) {
        bench_samples(b, keys[w], wall[w], ok ? *n : 0);
        bench_stats_of(wall[w], ok ? *n : 0, &st[w]);
    }
    json_knumber(b->json, "ratio_of_medians", ok ? st[1].median / st[0].median : NAN);
    free(wall[0]), free(wall[1]);
    for (int i = 0; i < made && i < 2; i++) rsm_destroy(ctx, &r[i]);
    return ok;
}
