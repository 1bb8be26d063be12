// Suite "rsm_target": issue 12's RSM selector (passes/rsm_select.h; docs/model-selection.md "RSM: the sample count").
// For each built-in box at the suite's size and the defaults (S 256; smoke: S 64): the converged indirect layer (every
// texel, F = 1), the pilot, then for targets 5, 2, 1 % the chosen N and filter, its predicted error, the achieved
// error of the image a render makes (rotation 0) and its RMS over 3 further random rotations (the prediction is of
// that mean), and the gather's wall time per submit (median of 3), next to the fixed default (N 224, the filter).
// Smoke: cornell only. Rows: rsm_target.pilot (scene), rsm_target.point (scene, target; target 0: the fixed default). Nothing is
// asserted (tests/test_rsm_target.c asserts the prediction against the achieved error).
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "harness.h"
#include "rsm_timing.h"
#include "passes/rsm_select.h"
#include "support/rsm_eval.h"

enum { ROTATIONS = 3, TIMED = 3 };

// The achieved error at rotation 0 and over the random rotations (RMS), and the median wall time of a frame's
// gather stages (bench_rsm_gather_times: the gather, filter and upsampling, one submit each, after one untimed).
static bool run_model(bench *b, rsm_testbed *t, const rsm_frame *C, const rsm_settings *d, const rsm_choice *c, double *e0,
                      double *e_rms, double *gather_ms)
{
    gpu_context *ctx = b->ctx;
    rsm_settings s = *d;
    s.samples = c->samples, s.filter = c->filter ? RSM_FILTER_ATROUS : RSM_FILTER_NONE, s.lowres = c->lowres;
    if (c->r_max > 0) s.r_max = c->r_max;
    double sum = 0, ms[TIMED];
    if (c->samples == 0 && c->lowres == 1) { // every texel at F = 1: the reference itself, timed by its own frame
        *e0 = *e_rms = 0, *gather_ms = C->wall_ms;
        return true;
    }
    for (int k = 0; k <= ROTATIONS; k++) {
        s.rotation_turns = k ? (float)(0.618034 * k - floor(0.618034 * k)) : 0.0f;
        rsm_renderer r;
        rsm_frame f;
        if (rsm_create(ctx, &t->gs, &s, &r)) return false;
        bool ok = rsm_frame_render(ctx, &r, &t->gs, &t->env, &t->cam, &f) == BN_OK;
        if (ok && k == 0) ok = bench_rsm_gather_times(ctx, &r, &t->cam, "bench.rsm_target", 1, TIMED, ms) == TIMED;
        rsm_destroy(ctx, &r);
        if (!ok) return false;
        double e = rsm_indirect_rel_rms(&f, C);
        rsm_frame_free(&f);
        if (k == 0) *e0 = e;
        else sum += e * e;
    }
    for (int i = 1; i < TIMED; i++)
        for (int j = i; j > 0 && ms[j] < ms[j - 1]; j--) {
            double x = ms[j];
            ms[j] = ms[j - 1], ms[j - 1] = x;
        }
    *e_rms = sqrt(sum / ROTATIONS), *gather_ms = ms[TIMED / 2];
    return true;
}

static void point(bench *b, const char *name, double target, const rsm_choice *c, bool ok, double e0, double e_rms, double ms)
{
    bench_begin(b, "rsm_target.point");
    bench_param_str(b, "scene", name);
    bench_param_num(b, "target", target);
    if (!ok) {
        bench_failed(b, "a render of the chosen model failed");
        bench_end(b);
        return;
    }
    json_knumber(b->json, "samples", c->samples);
    json_kbool(b->json, "filter", c->filter);
    json_knumber(b->json, "lowres", c->lowres);
    json_knumber(b->json, "rmax", c->r_max > 0 ? c->r_max : RSM_DEFAULT_RMAX);
    json_knumber(b->json, "cost_texels_per_pixel", c->cost);
    json_knumber(b->json, "predicted", c->predicted);
    json_knumber(b->json, "predicted_sd", c->predicted_sd);
    json_knumber(b->json, "draw_sd", c->draw_sd);
    json_kbool(b->json, "met", c->met);
    json_knumber(b->json, "achieved", e0);
    json_knumber(b->json, "achieved_rms_rotations", e_rms);
    json_knumber(b->json, "gather_ms", ms);
    bench_end(b);
    printf("  %-12s target %5.3f: N %4u F %u filter %-6s cost %7.1f predicted %.4f (sd %.4f, draw sd %.4f) achieved %.4f (rotations %.4f), gather %.1f ms\n",
           name, target, c->samples, c->lowres, c->filter ? "atrous" : "none", c->cost, c->predicted, c->predicted_sd, c->draw_sd, e0, e_rms, ms);
    fflush(stdout);
}

static void box(bench *b, const char *name)
{
    gpu_context *ctx = b->ctx;
    scene s;
    rsm_testbed t;
    if (scene_builtin(name, &s)) return;
    uint32_t w = b->width, h = b->height, S = b->smoke ? 64 : RSM_DEFAULT_SIZE;
    if (rsm_testbed_init(&t, ctx, &s, w, h, w, 0.5)) {
        scene_free(&s);
        return;
    }
    rsm_settings d = {.width = w, .height = h, .rsm_size = S, .samples = RSM_DEFAULT_SAMPLES, .r_max = RSM_DEFAULT_RMAX,
                      .indirect_scale = 1, .lowres = RSM_DEFAULT_LOWRES, .store_indirect = true,
                      .direct = {.shadow_size = b->smoke ? 256 : 1024, .pcf_radius = 1}};
    rsm_settings cs = d;
    cs.samples = 0, cs.lowres = 1;
    rsm_renderer r;
    rsm_frame C = {0};
    rsm_pilot p;
    bool made = rsm_create(ctx, &t.gs, &cs, &r) == BN_OK;
    bool ok = made && rsm_frame_render(ctx, &r, &t.gs, &t.env, &t.cam, &C) == BN_OK;
    if (made) rsm_destroy(ctx, &r);
    made = ok && rsm_create(ctx, &t.gs, &d, &r) == BN_OK;
    ok = made && rsm_pilot_run(ctx, &r, &t.gs, &t.env, &t.cam, &p) == BN_OK;
    if (made) rsm_destroy(ctx, &r);
    if (ok) {
        printf("  %s: converged %.1f s; pilot %u frames %.0f ms, alpha %.2f (none) %.2f (filter), filter bias %.4f\n", name,
               C.wall_ms / 1000, p.frames, p.ms, p.part[0].alpha, p.part[1].alpha, sqrt(p.part[1].bias2) / p.mean);
        bench_begin(b, "rsm_target.pilot");
        bench_param_str(b, "scene", name);
        bench_param_num(b, "width", w);
        bench_param_num(b, "height", h);
        json_knumber(b->json, "pilot_ms", p.ms);
        json_knumber(b->json, "frames", p.frames);
        json_knumber(b->json, "alpha_none", p.part[0].alpha);
        json_knumber(b->json, "alpha_filter", p.part[1].alpha);
        json_knumber(b->json, "filter_bias", sqrt(p.part[1].bias2) / p.mean);
        bench_end(b);
        double e0 = NAN, er = NAN, ms = NAN;
        rsm_choice c = {.samples = RSM_DEFAULT_SAMPLES, .filter = true, .lowres = RSM_DEFAULT_LOWRES, .family = 1,
                        .cost = (RSM_DEFAULT_SAMPLES + RSM_FILTER_COST) / (double)(RSM_DEFAULT_LOWRES * RSM_DEFAULT_LOWRES)};
        c.predicted = rsm_predict_error(&p, c.samples, 1, &c.predicted_sd);
        c.draw_sd = rsm_predict_draw_sd(&p, c.samples, 1);
        bool done = run_model(b, &t, &C, &d, &c, &e0, &er, &ms); // before the call: its arguments read e0, er, ms
        point(b, name, 0, &c, done, e0, er, ms);
        static const double targets[] = {0.05, 0.02, 0.01};
        for (int k = 0; k < 3; k++) {
            rsm_choose_model(&p, targets[k], -1, true, S, RSM_DEFAULT_LOWRES, &c);
            done = run_model(b, &t, &C, &d, &c, &e0, &er, &ms);
            point(b, name, targets[k], &c, done, e0, er, ms);
        }
    }
    rsm_frame_free(&C);
    rsm_testbed_finish(&t, ctx);
    scene_free(&s);
}

void bench_suite_rsm_target(bench *b)
{
    box(b, "cornell");
    if (!b->smoke) box(b, "cornell-open");
}
