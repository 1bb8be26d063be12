// Suite "rsm_temporal": issue 14's temporal accumulation (passes/rsm_temporal.h). For each built-in box at the
// defaults, a static camera: the relative RMS error of the accumulated indirect layer against the converged one
// (every texel, F = 1, the same RSM; rsm_indirect_rel_rms) after 1 (= today's single default frame, bit for bit),
// 4, 16 and 32 frames (the low-resolution grid jittered per frame, the default, and fixed), and the per-frame cost: the temporal pass's GPU time, the gather's, and the whole frame's wall
// time per submit (medians over the frames after the first). Rows: rsm_temporal.point (scene, frames). Nothing is
// asserted (tests/test_rsm_temporal.c asserts the error's fall and the rejection).
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "harness.h"
#include "passes/rsm_temporal.h"
#include "support/rsm_eval.h"

static double median(double *v, int n)
{
    for (int i = 1; i < n; i++)
        for (int j = i; j > 0 && v[j] < v[j - 1]; j--) {
            double t = v[j];
            v[j] = v[j - 1], v[j - 1] = t;
        }
    return n ? (n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2])) : NAN;
}

// 32 frames of setting d accumulated at a static camera against the converged layer C; rows at 1, 4, 16, 32.
static void accumulate(bench *b, rsm_testbed *t, const rsm_frame *C, const char *name, const char *label, const rsm_settings *d, float m0,
                       bool fixed_grid)
{
    gpu_context *ctx = b->ctx;
    uint32_t w = d->width, h = d->height;
    rsm_renderer r;
    rsm_temporal tp;
    memset(&tp, 0, sizeof tp);
    bool ok = rsm_create(ctx, &t->gs, d, &r) == BN_OK;
    ok = ok && rsm_temporal_create(ctx, &(rsm_temporal_desc){.name = "bench.temporal", .width = w, .height = h, .filter_m0 = m0,
                                                               .fixed_grid = fixed_grid}, &tp) == BN_OK;
    int last = b->smoke ? 4 : 32, n = 0;
    double wall[32], tms[32], gms[32];
    for (int k = 1; ok && k <= last; k++) {
        VkCommandBuffer cmd = gpu_cmd_begin(ctx, "bench.rsm_temporal");
        rsm_frame_begin(ctx, &r, cmd);
        rsm_temporal_frame_begin(&tp, &r);
        rsm_record(ctx, cmd, &r, &t->gs, &t->env, &t->cam);
        rsm_temporal_record(ctx, cmd, &tp, &r, &t->cam);
        double ms;
        if (gpu_cmd_submit_wait(ctx, cmd, &ms)) break;
        rsm_collect(ctx, &r);
        if (k > 1) wall[n] = ms, tms[n] = gpu_timer_ms(&r.timer, RSM_TEMPORAL), gms[n++] = gpu_timer_ms(&r.timer, RSM_GATHER);
        if (k != 1 && k != 4 && k != 16 && k != last) continue;
        rsm_frame f = *C;
        f.indirect = malloc((size_t)w * h * 16);
        if (!f.indirect || gpu_image_readback(ctx, &tp.indirect, 0, f.indirect, (size_t)w * h * 16)) {
            free(f.indirect);
            break;
        }
        double e = rsm_indirect_rel_rms(&f, C);
        free(f.indirect);
        bench_begin(b, "rsm_temporal.point");
        bench_param_str(b, "scene", name);
        bench_param_str(b, "setting", label);
        bench_param_num(b, "width", w);
        bench_param_num(b, "height", h);
        bench_param_num(b, "frames", k);
        bench_param_num(b, "max_frames", tp.desc.max_frames);
        bench_param_num(b, "filter_m0", tp.desc.filter_m0 > 0 ? tp.desc.filter_m0 : 0);
        bench_param_str(b, "grid", fixed_grid ? "fixed" : "jittered");
        json_knumber(b->json, "rel_rms", e);
        bench_end(b);
        printf("  %-12s %-22s %ux%u, %2d frames accumulated: relative RMS error %.4f\n", name, label, w, h, k, e);
        fflush(stdout);
    }
    if (n) {
        double mt = median(tms, n), mg = median(gms, n), mw = median(wall, n);
        bench_begin(b, "rsm_temporal.cost");
        bench_param_str(b, "scene", name);
        bench_param_str(b, "setting", label);
        bench_samples(b, "frame_wall_ms", wall, n);
        json_knumber(b->json, "temporal_gpu_ms_median", mt);
        json_knumber(b->json, "gather_gpu_ms_median", mg);
        bench_end(b);
        printf("  %-12s %-22s per frame (median of %d): temporal pass %.2f ms, gather %.2f ms, frame %.2f ms wall\n", name, label, n, mt,
               mg, mw);
    }
    rsm_temporal_destroy(ctx, &tp);
    rsm_destroy(ctx, &r);
}

// One box: the converged layer, then the defaults, the defaults with the filter's relaxation off or at another m0, and
// three variants a temporal accumulation changes the balance of: fewer filter passes (less blur, more noise to
// average) and flux sampling without the filter (unbiased).
static void box(bench *b, const char *name, bool grid_only)
{
    gpu_context *ctx = b->ctx;
    scene s;
    rsm_testbed t;
    if (scene_builtin(name, &s)) return;
    uint32_t w = b->width, h = b->height;
    if (rsm_testbed_init(&t, ctx, &s, w, h, w, 0.5)) {
        scene_free(&s);
        return;
    }
    rsm_settings d = {.width = w, .height = h, .rsm_size = b->smoke ? 64 : RSM_DEFAULT_SIZE, .samples = RSM_DEFAULT_SAMPLES,
                      .r_max = RSM_DEFAULT_RMAX, .indirect_scale = 1, .lowres = RSM_DEFAULT_LOWRES, .store_indirect = true,
                      .direct = {.shadow_size = b->smoke ? 256 : 1024, .pcf_radius = 1}};
    rsm_settings cs = d;
    cs.samples = 0, cs.lowres = 1;
    rsm_renderer r;
    rsm_frame C = {0};
    bool made = rsm_create(ctx, &t.gs, &cs, &r) == BN_OK;
    bool ok = made && rsm_frame_render(ctx, &r, &t.gs, &t.env, &t.cam, &C) == BN_OK;
    if (made) rsm_destroy(ctx, &r);
    if (ok) {
        printf("  converged %s: %.1f s\n", name, C.wall_ms / 1000);
        accumulate(b, &t, &C, name, "defaults", &d, 0, false);
        // The low-resolution grid fixed (the default before 2026-12-25's jitter, docs/rsm-temporal.md "The jittered grid").
        accumulate(b, &t, &C, name, "fixed grid", &d, 0, true);
        rsm_settings u = d;
        u.filter = RSM_FILTER_NONE;
        if (grid_only) {
            // Without the filter: what each grid converges to alone (the pattern's bias and the interpolation's).
            accumulate(b, &t, &C, name, "--filter none", &u, 0, false);
            accumulate(b, &t, &C, name, "--filter none, fixed grid", &u, 0, true);
        } else {
            // The filter's relaxation with the history off (the full filter every frame: the default before
            // 2026-12-25's relaxation) and at half and twice the default m0.
            accumulate(b, &t, &C, name, "--temporal-relax 0", &d, -1, false);
            accumulate(b, &t, &C, name, "--temporal-relax 4", &d, 4, false);
            accumulate(b, &t, &C, name, "--temporal-relax 16", &d, 16, false);
            rsm_settings v = d;
            v.filter = RSM_FILTER_ATROUS, v.filter_passes = 1;
            accumulate(b, &t, &C, name, "--filter atrous:1", &v, 0, false);
            v.filter = RSM_FILTER_NONE;
            accumulate(b, &t, &C, name, "--filter none", &v, 0, false);
            v.sampling = RSM_SAMPLING_FLUX;
            accumulate(b, &t, &C, name, "--sampling flux, no filter", &v, 0, false);
        }
    }
    rsm_frame_free(&C);
    rsm_testbed_finish(&t, ctx);
    scene_free(&s);
}

void bench_suite_rsm_temporal(bench *b)
{
    box(b, "cornell", false);
    if (!b->smoke) box(b, "cornell-open", false);
}

// Suite "rsm_jitter": the first two settings of rsm_temporal (the defaults, whose low-resolution grid is jittered per
// frame, and the same with the grid fixed), then both without the filter: docs/rsm-temporal.md "The jittered grid".
void bench_suite_rsm_jitter(bench *b)
{
    box(b, "cornell", true);
    if (!b->smoke) box(b, "cornell-open", true);
}
