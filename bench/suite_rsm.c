// Suite "rsm": reflective shadow maps (passes/rsm.h). For every setting, the cost (wall time per submit: on
// lavapipe the gather's timestamps can be far off, platform-notes.md 3) next to the error it gives against the
// CPU one-bounce reference (passes/rsm_reference.h, at one pixel of every 4 x 4 block), region by region: the data of
// an error-against-time chart. Measurements:
//   rsm.frame       the default settings: whole frames (static light, and the light moving: shadow map + RSM
//                   re-rendered every frame), and each stage submitted on its own
//   rsm.gather      sweeps over N, the RSM size, the output resolution, the low-resolution factor, r_max, the
//                   weights, the pattern rotation and --sampling flux against N (gather stage wall time + error +
//                   recomputed fraction)
//   rsm.stability   flicker under small light steps (fixed and rotated pattern), near-contact corners, grazing
//                   light, thin geometry
//   rsm.visibility  what RSM leaves out by design: the reference with the indirect segment's visibility tested
//                   (the one-bounce light a path tracer computes) over the reference without it, region by region
// Nothing is asserted (the tests do that, on smaller cases).
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "harness.h"
#include "rsm_timing.h"
#include "support/rsm_eval.h"

static rsm_settings defaults(const bench *b, uint32_t w, uint32_t h)
{
    // The estimator as this suite's tables in docs/rsm.md measured it (the defaults of 2026-12-14: N 160, r_max 0.7,
    // the fixed pattern, no filter); suite rsm_clean measures the defaults since 2026-12-24.
    return (rsm_settings){.width = w, .height = h, .rsm_size = b->smoke ? 64 : RSM_DEFAULT_SIZE, .samples = 160,
                          .r_max = 0.7f, .indirect_scale = 1, .lowres = RSM_DEFAULT_LOWRES,
                          .pattern = RSM_PATTERN_FIXED, .filter = RSM_FILTER_NONE,
                          .direct = {.shadow_size = b->smoke ? 256 : 1024, .pcf_radius = 1}};
}

// The error object of a row; e NULL (a failed render): "error": null and "nonfinite": null.
static void write_error(bench *b, const rsm_error *e)
{
    json_key(b->json, "error");
    if (!e) {
        json_null(b->json);
        json_key(b->json, "nonfinite");
        json_null(b->json);
        return;
    }
    json_object_begin(b->json);
    for (int r = 0; r < RSM_REGION_COUNT; r++) {
        if (!e->pixels[r]) continue;
        json_key(b->json, rsm_region_names[r]);
        json_object_begin(b->json);
        json_knumber(b->json, "rel_l1", e->rel_l1[r]);
        json_knumber(b->json, "rel_rms", e->rel_rms[r]);
        json_knumber(b->json, "mean_ratio", e->ref_mean[r] > 0 ? e->gpu_mean[r] / e->ref_mean[r] : NAN);
        json_knumber(b->json, "max_ratio", e->max_ratio[r]);
        json_knumber(b->json, "ref_mean", e->ref_mean[r]);
        json_kint(b->json, "pixels", e->pixels[r]);
        json_object_end(b->json);
    }
    json_object_end(b->json);
    json_kint(b->json, "nonfinite", e->nonfinite);
}

static void params(bench *b, const char *scene, const rsm_settings *s)
{
    bench_param_str(b, "scene", scene);
    bench_param_num(b, "width", s->width);
    bench_param_num(b, "height", s->height);
    bench_param_num(b, "rsm_size", s->rsm_size);
    bench_param_num(b, "samples", s->samples); // 0 = every texel
    bench_param_num(b, "r_max", s->r_max);
    bench_param_num(b, "lowres", s->lowres);
    bench_param_str(b, "weights", s->paper_weights ? "paper" : "normalized");
    json_kbool(b->json, "rotate", s->rotate);
    bench_param_num(b, "up_min", s->up_min ? s->up_min : RSM_DEFAULT_UP_MIN);
    bench_param_str(b, "sampling", s->sampling == RSM_SAMPLING_FLUX ? "flux" : "pattern");
}

// A frame rendered and read back; fails at fault point `point` (bench_fault) for the tests.
static bn_result render(bench *b, const char *point, rsm_renderer *r, rsm_testbed *t, rsm_frame *f)
{
    if (bench_fault(point)) return BN_EFAIL;
    return rsm_frame_render(b->ctx, r, &t->gs, &t->env, &t->cam, f);
}

// The row of a measurement that could not be made: its settings (key: "sweep" or "case", may be NULL), "failed",
// and a null error.
static void failed_row(bench *b, const char *name, const char *key, const char *value, const char *label, const rsm_settings *s,
                       const char *why)
{
    bench_begin(b, name);
    if (key) bench_param_str(b, key, value);
    params(b, label, s);
    bench_failed(b, why);
    write_error(b, NULL);
    bench_end(b);
}

static int frames_for(const bench *b, const rsm_settings *s)
{
    // Expensive points (full-resolution gathers with many samples, exhaustive sums) get fewer frames.
    double work = (double)s->width * s->height * (s->samples ? s->samples : (double)s->rsm_size * s->rsm_size) /
                  (s->lowres > 1 ? 8.0 : 1.0);
    int n = b->frames;
    if (work > 2e8) n = 2;
    else if (work > 5e7) n = n < 5 ? n : 5;
    return n;
}

// One setting: the error of a frame, then `frames` gather-only submits (after `warmup`) timed by wall clock.
static void measure_gather(bench *b, rsm_testbed *t, const char *label, const char *sweep, const rsm_settings *s)
{
    gpu_context *ctx = b->ctx;
    rsm_renderer r;
    if (rsm_create(ctx, &t->gs, s, &r)) {
        failed_row(b, "rsm.gather", "sweep", sweep, label, s, "rsm_create failed");
        return;
    }
    rsm_frame f;
    if (render(b, "rsm.gather", &r, t, &f)) {
        failed_row(b, "rsm.gather", "sweep", sweep, label, s, "the frame did not render");
        rsm_destroy(ctx, &r);
        return;
    }
    rsm_error e;
    rsm_compare(t->s, &t->rcv, t->E_ref, &f, 1.0, NULL, &e);
    rsm_frame_free(&f);
    int frames = frames_for(b, s);
    double *wall = bn_xcalloc((size_t)frames, sizeof *wall);
    int n = bench_rsm_gather_times(ctx, &r, &t->cam, "bench.rsm.gather", b->warmup, frames, wall);
    if (n < frames) {
        failed_row(b, "rsm.gather", "sweep", sweep, label, s, "a gather submit failed");
        free(wall);
        rsm_destroy(ctx, &r);
        return;
    }
    bench_begin(b, "rsm.gather");
    bench_param_str(b, "sweep", sweep);
    params(b, label, s);
    bench_samples(b, "gather_wall_ms", wall, n);
    bench_param_num(b, "recomputed_fraction", r.recomputed_fraction);
    write_error(b, &e);
    bench_end(b);
    bench_stats st;
    bench_stats_of(wall, n, &st);
    char series[96] = "", pl[16] = "";
    if (!strcmp(sweep, "samples") && s->samples)
        snprintf(series, sizeof series, "%s: N (labels), F = %u", label, s->lowres), snprintf(pl, sizeof pl, "%u", s->samples);
    else if (!strcmp(sweep, "rsm_size"))
        snprintf(series, sizeof series, "%s: RSM size (labels), F = %u", label, s->lowres), snprintf(pl, sizeof pl, "%u", s->rsm_size);
    else if (!strcmp(sweep, "flux"))
        snprintf(series, sizeof series, "%s: --sampling flux, N (labels), F = %u", label, s->lowres), snprintf(pl, sizeof pl, "%u", s->samples);
    else if (!strcmp(sweep, "lowres") && !s->rotate)
        snprintf(series, sizeof series, "%s: F (labels)", label), snprintf(pl, sizeof pl, "F%u", s->lowres);
    if (series[0]) bench_chart_point(b, BENCH_CHART_RSM_ERROR_TIME, series, pl, st.median, e.rel_l1[RSM_REGION_ALL]);
    printf("  %-10s %-12s %4ux%-4u S %4u N %4u F %u m %u r %.2f%s%s: gather %8.2f ms, recomputed %5.1f%%, error all %.3f"
           " (floor %.3f walls %.3f ceiling %.3f boxes %.3f)\n", sweep, label, s->width, s->height, s->rsm_size, s->samples,
           s->lowres, s->up_min ? s->up_min : RSM_DEFAULT_UP_MIN, s->r_max, s->paper_weights ? " paper" : s->sampling == RSM_SAMPLING_FLUX ? " flux" : "", s->rotate ? " rot" : "", st.median, 100 * r.recomputed_fraction,
           e.rel_l1[RSM_REGION_ALL], e.rel_l1[RSM_REGION_FLOOR], e.rel_l1[RSM_REGION_WALLS], e.rel_l1[RSM_REGION_CEILING],
           e.rel_l1[RSM_REGION_BOXES]);
    free(wall);
    rsm_destroy(ctx, &r);
}

// The default settings: whole frames with a static and with a moving light, and each stage on its own.
static void measure_frame(bench *b, rsm_testbed *t, const char *label)
{
    gpu_context *ctx = b->ctx;
    rsm_settings s = defaults(b, t->cam.width, t->cam.height);
    rsm_renderer r;
    if (rsm_create(ctx, &t->gs, &s, &r)) {
        failed_row(b, "rsm.frame", NULL, NULL, label, &s, "rsm_create failed");
        return;
    }
    int total = b->warmup + b->frames;
    double *wall[6];
    for (int i = 0; i < 6; i++) wall[i] = calloc((size_t)total, sizeof(double));
    int n = 0;
    progress p;
    char what[128];
    snprintf(what, sizeof what, "rsm frame %s", label);
    progress_begin(&p, what, (uint64_t)total);
    for (int k = 0; k < total; k++) {
        double ms[6];
        bool ok = true;
        for (int kind = 0; kind < 2 && ok; kind++) { // 0 static light, 1 moving light (everything re-rendered)
            if (kind) r.maps_dirty = true;
            VkCommandBuffer cmd = gpu_cmd_begin(ctx, "bench.rsm.frame");
            rsm_frame_begin(ctx, &r, cmd);
            rsm_record(ctx, cmd, &r, &t->gs, &t->env, &t->cam);
            ok = gpu_cmd_submit_wait(ctx, cmd, &ms[kind]) == BN_OK;
            rsm_collect(ctx, &r);
        }
        // The stages one by one, the light moving (shadow maps and RSM re-rendered).
        r.maps_dirty = true;
        for (int st = 0; st < 3 && ok; st++) {
            VkCommandBuffer cmd = gpu_cmd_begin(ctx, "bench.rsm.stage");
            rsm_frame_begin(ctx, &r, cmd);
            if (st == 0) rsm_record_direct(ctx, cmd, &r, &t->gs, &t->env, &t->cam);
            if (st == 1) rsm_record_maps(ctx, cmd, &r, &t->gs);
            if (st == 2) rsm_record_gather(ctx, cmd, &r, &t->cam);
            ok = gpu_cmd_submit_wait(ctx, cmd, &ms[2 + st]) == BN_OK;
            rsm_collect(ctx, &r);
        }
        if (!ok) break;
        ms[5] = r.recomputed_fraction;
        progress_update(&p, (uint64_t)k + 1);
        if (k < b->warmup) continue;
        for (int i = 0; i < 6; i++) wall[i][n] = ms[i];
        n++;
    }
    progress_end(&p);
    rsm_frame f;
    rsm_error e;
    const char *why = n < b->frames ? "a submit failed" : render(b, "rsm.frame", &r, t, &f) ? "the frame did not render" : NULL;
    if (why) {
        failed_row(b, "rsm.frame", NULL, NULL, label, &s, why);
        for (int i = 0; i < 6; i++) free(wall[i]);
        rsm_destroy(ctx, &r);
        return;
    }
    rsm_compare(t->s, &t->rcv, t->E_ref, &f, 1.0, NULL, &e);
    rsm_frame_free(&f);
    bench_begin(b, "rsm.frame");
    params(b, label, &s);
    bench_param_num(b, "triangles", t->s->index_count / 3);
    bench_param_num(b, "rsm_lights", r.light_count);
    bench_samples(b, "wall_ms", wall[0], n); // the harness's common key: the whole frame, static light
    bench_samples(b, "moving_light_wall_ms", wall[1], n);
    json_key(b->json, "stage_wall_ms");
    json_object_begin(b->json);
    bench_samples(b, "direct", wall[2], n);
    bench_samples(b, "maps", wall[3], n);
    bench_samples(b, "gather", wall[4], n);
    json_object_end(b->json);
    bench_samples(b, "recomputed_fraction", wall[5], n);
    json_key(b->json, "gpu_ms"); // timestamps of the last frame (secondary; see above)
    json_object_begin(b->json);
    for (int i = 0; i < RASTER_SCOPE_COUNT; i++) json_knumber(b->json, raster_scope_names[i], gpu_timer_ms(&r.direct.timer, i));
    for (int i = 0; i < RSM_SCOPE_COUNT; i++) json_knumber(b->json, rsm_scope_names[i], gpu_timer_ms(&r.timer, i));
    json_object_end(b->json);
    write_error(b, &e);
    bench_end(b);
    bench_stats a, m, st[3];
    bench_stats_of(wall[0], n, &a);
    bench_stats_of(wall[1], n, &m);
    for (int i = 0; i < 3; i++) bench_stats_of(wall[2 + i], n, &st[i]);
    printf("  frame    %-12s %4ux%-4u default: static %7.2f ms, moving light %7.2f ms (median; min %.2f / %.2f); stages direct %.2f,"
           " maps %.2f, gather %.2f; error all %.3f\n", label, s.width, s.height, a.median, m.median, a.min, m.min, st[0].median,
           st[1].median, st[2].median, e.rel_l1[RSM_REGION_ALL]);
    for (int i = 0; i < 6; i++) free(wall[i]);
    rsm_destroy(ctx, &r);
}

// The paper's speed-up, measured robustly on a noisy machine: the full-resolution and the low-resolution gather
// submitted alternately, frame after frame, so that both see the same load; the ratio of their medians next to
// the ratio of their errors (the target: >= 8x faster at <= 1.2x the error).
static void measure_speedup(bench *b, rsm_testbed *t, const char *label, uint32_t samples)
{
    gpu_context *ctx = b->ctx;
    rsm_settings s[2];
    rsm_renderer r[2];
    rsm_error e[2];
    int made = 0;
    const char *why = NULL;
    for (int i = 0; i < 2 && !why; i++) {
        s[i] = defaults(b, t->cam.width, t->cam.height);
        s[i].samples = samples, s[i].lowres = i ? RSM_DEFAULT_LOWRES : 1;
        if (rsm_create(ctx, &t->gs, &s[i], &r[i])) {
            why = "rsm_create failed";
            break;
        }
        made++;
        rsm_frame f;
        if (render(b, "rsm.speedup", &r[i], t, &f)) {
            why = i ? "the low-resolution frame did not render" : "the full-resolution frame did not render";
            break;
        }
        rsm_compare(t->s, &t->rcv, t->E_ref, &f, 1.0, NULL, &e[i]);
        rsm_frame_free(&f);
    }
    if (why) {
        bench_begin(b, "rsm.speedup");
        params(b, label, &s[made == 2 ? 1 : 0]);
        bench_failed(b, why);
        static const char *nulls[] = {"speedup", "full_error", "lowres_error", "error_ratio"};
        for (int i = 0; i < 4; i++) bench_param_num(b, nulls[i], NAN);
        bench_end(b);
    } else {
        int frames = samples > 400 ? 3 : b->frames < 8 ? b->frames : 8, n = 0;
        double *w[2] = {calloc((size_t)frames, sizeof(double)), calloc((size_t)frames, sizeof(double))};
        for (int k = 0; k < frames + 1; k++) {
            double ms[2];
            bool ok = true;
            for (int i = 0; i < 2 && ok; i++) {
                VkCommandBuffer cmd = gpu_cmd_begin(ctx, "bench.rsm.speedup");
                rsm_frame_begin(ctx, &r[i], cmd);
                rsm_record_gather(ctx, cmd, &r[i], &t->cam);
                ok = gpu_cmd_submit_wait(ctx, cmd, &ms[i]) == BN_OK;
                rsm_collect(ctx, &r[i]);
            }
            if (!ok) break;
            if (k == 0) continue; // warm-up
            w[0][n] = ms[0], w[1][n] = ms[1], n++;
        }
        bench_stats a, c;
        bench_begin(b, "rsm.speedup");
        if (n < frames) bench_failed(b, "a gather submit failed"), n = 0; // the stats and the speed-up null
        params(b, label, &s[1]);
        bench_samples(b, "full_gather_wall_ms", w[0], n);
        bench_samples(b, "lowres_gather_wall_ms", w[1], n);
        bench_stats_of(w[0], n, &a);
        bench_stats_of(w[1], n, &c);
        bench_param_num(b, "speedup", a.median / c.median);
        bench_param_num(b, "full_error", e[0].rel_l1[RSM_REGION_ALL]);
        bench_param_num(b, "lowres_error", e[1].rel_l1[RSM_REGION_ALL]);
        bench_param_num(b, "error_ratio", e[1].rel_l1[RSM_REGION_ALL] / e[0].rel_l1[RSM_REGION_ALL]);
        bench_param_num(b, "recomputed_fraction", r[1].recomputed_fraction);
        bench_end(b);
        printf("  speedup  %-12s N %4u: F = 1 %8.2f ms, F = %u %7.2f ms (medians of %d alternated): %.2fx faster; error %.3f vs %.3f"
               " (%.2fx)\n", label, samples, a.median, RSM_DEFAULT_LOWRES, c.median, n, a.median / c.median, e[0].rel_l1[RSM_REGION_ALL],
               e[1].rel_l1[RSM_REGION_ALL], e[1].rel_l1[RSM_REGION_ALL] / e[0].rel_l1[RSM_REGION_ALL]);
        free(w[0]), free(w[1]);
    }
    for (int i = 0; i < made; i++) rsm_destroy(ctx, &r[i]);
}

static void sweeps(bench *b, rsm_testbed *t, const char *label)
{
    uint32_t w = t->cam.width, h = t->cam.height;
    rsm_settings d = defaults(b, w, h);
    static const uint32_t ns[] = {16, 32, 64, 128, 160, 256, 400, 1024};
    static const uint32_t ns_smoke[] = {16, 64};
    const uint32_t *nl = b->smoke ? ns_smoke : ns;
    int nn = b->smoke ? 2 : (int)(sizeof ns / sizeof *ns);
    for (int fi = 0; fi < 2; fi++)
        for (int i = 0; i < nn; i++) {
            rsm_settings s = d;
            s.samples = nl[i], s.lowres = fi ? RSM_DEFAULT_LOWRES : 1;
            if (!fi && nl[i] > 400) continue;
            measure_gather(b, t, label, "samples", &s);
        }
    rsm_settings all = d; // N = every texel, on a smaller map
    all.samples = 0, all.rsm_size = b->smoke ? 32 : 128;
    measure_gather(b, t, label, "samples", &all);
    static const uint32_t sizes[] = {64, 128, 256, 512, 1024};
    for (int i = 0; i < (b->smoke ? 2 : 5); i++) {
        rsm_settings s = d;
        s.rsm_size = sizes[i];
        measure_gather(b, t, label, "rsm_size", &s);
    }
    // --smoke: every kind of row once (F 1 and 8 for the chart's line, the rotated pattern at F 8), not the whole sweep.
    static const uint32_t fs[] = {1, 2, 4, 8}, fs_smoke[] = {1, 8};
    for (int i = 0; i < (b->smoke ? 2 : 4); i++) {
        rsm_settings s = d;
        s.lowres = b->smoke ? fs_smoke[i] : fs[i];
        measure_gather(b, t, label, "lowres", &s);
        s.rotate = true;
        if (!b->smoke || i == 1) measure_gather(b, t, label, "lowres", &s);
    }
    // The speed-up at the default N and at more samples, where the upsampling's fixed cost weighs less.
    measure_speedup(b, t, label, 160);
    if (!b->smoke) {
        measure_speedup(b, t, label, 400);
        measure_speedup(b, t, label, 1024);
    }
    // How many corners must serve a pixel (the paper: 3).
    for (uint32_t m = 1; m <= (b->smoke ? 1u : 3u); m++) { // --smoke: 1 (the default, 2, is in every other row)
        rsm_settings s = d;
        s.up_min = m;
        measure_gather(b, t, label, "up_min", &s);
    }
    static const float rs[] = {0.1f, 0.2f, 0.3f, 0.5f, 0.7f, 1.0f, 1.42f};
    for (int i = 0; i < (b->smoke ? 1 : 7); i++) {
        rsm_settings s = d;
        s.r_max = rs[i];
        measure_gather(b, t, label, "r_max", &s);
        s.paper_weights = true;
        measure_gather(b, t, label, "r_max", &s);
    }
    // Flux importance sampling (--sampling flux, docs/rsm.md "Importance sampling") against N, at F = 4: a series of
    // the error-against-time chart beside the pattern's.
    for (int i = 0; i < nn; i++) {
        rsm_settings s = d;
        s.samples = nl[i], s.sampling = RSM_SAMPLING_FLUX;
        measure_gather(b, t, label, "flux", &s);
    }
}

// Output resolution: a test bed per size (the reference on a grid of about 14400 receivers each); where a size's bed
// would be the suite's own (the same size, stride and cells: the smoke run's 160x90, the full run's 640x360), that one
// serves, its reference not computed again. --smoke: the run's size.
static void resolutions(bench *b, rsm_testbed *own, const char *label)
{
    static const uint32_t sz[3][2] = {{320, 180}, {640, 360}, {1280, 720}};
    for (int i = 0; i < (b->smoke ? 1 : 3); i++) {
        uint32_t w = b->smoke ? b->width : sz[i][0], h = b->smoke ? b->height : sz[i][1], stride = w >= 320 ? w / 160 : 1;
        double cell = b->smoke ? 0.12 : 0.04;
        rsm_testbed bed, *t = own;
        if (w != own->cam.width || h != own->cam.height || stride != own->stride || cell != own->cell_m) {
            if (rsm_testbed_init(&bed, b->ctx, own->s, w, h, stride, cell)) continue;
            t = &bed;
        }
        rsm_settings d = defaults(b, w, h);
        measure_gather(b, t, label, "resolution", &d);
        d.lowres = 1;
        measure_gather(b, t, label, "resolution", &d);
        if (t != own) rsm_testbed_finish(&bed, b->ctx);
    }
}

// Stability: flicker when the light turns by small steps (the static pixels' frame-to-frame change, next to the
// reference's own change), for the fixed and the rotated pattern, at full and low resolution.
static void flicker(bench *b, rsm_testbed *t, const char *label)
{
    int steps = b->smoke ? 2 : 4;
    float step_deg = 0.25f;
    int li = -1;
    for (uint32_t i = 0; i < t->s->light_count && li < 0; i++)
        if (t->s->lights[i].type != SCENE_LIGHT_POINT) li = (int)i;
    if (li < 0) return;
    scene_light saved = t->s->lights[li];
    // The reference at every step (the true change), once; step 0's is the bed's own (the light as it is).
    size_t n = 3 * (size_t)t->cam.width * t->cam.height;
    double **refs = calloc((size_t)steps + 1, sizeof *refs);
    for (int k = 0; k <= steps; k++) {
        t->s->lights[li] = saved;
        rsm_turn_light(&t->s->lights[li], 0, (float)(k * step_deg * M_PI / 180));
        refs[k] = malloc(n * sizeof(double));
        if (k) rsm_testbed_update_reference(t);
        memcpy(refs[k], t->E_ref, n * sizeof(double));
    }
    double ref_change = 0;
    {
        // The reference's frame-to-frame change, in the units of rsm_flicker (radiance, pooled RMS / mean).
        double sq = 0, sum = 0;
        size_t cnt = 0;
        for (int k = 0; k < steps; k++)
            for (size_t i = 0; i < n / 3; i++) {
                if (t->rcv.surface[i] < 0) continue;
                const scene_material *m = &t->s->materials[t->s->surfaces[t->rcv.surface[i]].material];
                for (int c = 0; c < 3; c++) {
                    double a = m->base_color[c] / M_PI * refs[k][3 * i + c], bb = m->base_color[c] / M_PI * refs[k + 1][3 * i + c];
                    sq += (a - bb) * (a - bb), sum += a, cnt++;
                }
            }
        ref_change = cnt && sum > 0 ? sqrt(sq / cnt) / (sum / cnt) : 0;
    }
    for (int cfg = 0; cfg < 4; cfg++) {
        rsm_settings s = defaults(b, t->cam.width, t->cam.height);
        s.rotate = cfg & 1, s.lowres = cfg & 2 ? RSM_DEFAULT_LOWRES : 1;
        rsm_renderer r;
        t->s->lights[li] = saved;
        if (rsm_create(b->ctx, &t->gs, &s, &r)) {
            failed_row(b, "rsm.stability", "case", "flicker", label, &s, "rsm_create failed");
            continue;
        }
        rsm_frame prev = {0}, cur;
        double fl_sum = 0, err_sum = 0;
        bool ok = true;
        for (int k = 0; k <= steps && ok; k++) {
            t->s->lights[li] = saved;
            rsm_turn_light(&t->s->lights[li], 0, (float)(k * step_deg * M_PI / 180));
            r.maps_dirty = true;
            if (!(ok = !render(b, "rsm.stability", &r, t, &cur))) break;
            rsm_error e;
            rsm_compare(t->s, &t->rcv, refs[k], &cur, 1.0, NULL, &e);
            err_sum += e.rel_l1[RSM_REGION_ALL];
            if (k) fl_sum += rsm_flicker(&prev, &cur);
            rsm_frame_free(&prev);
            prev = cur;
        }
        rsm_frame_free(&prev);
        bench_begin(b, "rsm.stability");
        bench_param_str(b, "case", "flicker");
        params(b, label, &s);
        bench_param_num(b, "step_deg", step_deg);
        bench_param_num(b, "steps", steps);
        if (!ok) bench_failed(b, "a frame did not render");
        bench_param_num(b, "flicker", ok ? fl_sum / steps : NAN);
        bench_param_num(b, "reference_change", ref_change);
        bench_param_num(b, "mean_error", ok ? err_sum / (steps + 1) : NAN);
        bench_end(b);
        printf("  flicker  %-12s F %u%s: frame-to-frame change %.4f (reference's own change %.4f), mean error %.3f\n", label,
               s.lowres, s.rotate ? " rotated" : " fixed  ", fl_sum / steps, ref_change, err_sum / (steps + 1));
        rsm_destroy(b->ctx, &r);
    }
    t->s->lights[li] = saved;
    memcpy(t->E_ref, refs[0], n * sizeof(double)); // the reference at the light as it was, without computing it again
    for (int k = 0; k <= steps; k++) free(refs[k]);
    free(refs);
}

// A stability case: the error of the default settings (and of F = 1) on a whole scene or a mask of it.
static void stability_case(bench *b, rsm_testbed *t, const char *label, const char *which, const uint8_t *mask, int region)
{
    for (int full = 0; full < 2; full++) {
        rsm_settings s = defaults(b, t->cam.width, t->cam.height);
        if (full) s.lowres = 1;
        rsm_renderer r;
        if (rsm_create(b->ctx, &t->gs, &s, &r)) {
            failed_row(b, "rsm.stability", "case", which, label, &s, "rsm_create failed");
            continue;
        }
        rsm_frame f;
        if (render(b, "rsm.stability", &r, t, &f)) {
            failed_row(b, "rsm.stability", "case", which, label, &s, "the frame did not render");
        } else {
            rsm_error e;
            rsm_compare(t->s, &t->rcv, t->E_ref, &f, 1.0, mask, &e);
            bench_begin(b, "rsm.stability");
            bench_param_str(b, "case", which);
            params(b, label, &s);
            write_error(b, &e);
            bench_end(b);
            printf("  %-8s %-12s F %u: region %s error %.3f, mean ratio %.3f, max ratio %.2f (%u pixels), non-finite %u\n", which,
                   label, s.lowres, rsm_region_names[region], e.rel_l1[region],
                   e.ref_mean[region] > 0 ? e.gpu_mean[region] / e.ref_mean[region] : NAN, e.max_ratio[region], e.pixels[region],
                   e.nonfinite);
            rsm_frame_free(&f);
        }
        rsm_destroy(b->ctx, &r);
    }
}

// The visibility RSM ignores: the reference with and without visibility on the indirect segment (80x45, 6 cm
// cells: a ray per receiver and cell).
static void visibility(bench *b, scene *s, const char *label)
{
    uint32_t w = b->smoke ? 32 : 80, h = b->smoke ? 18 : 45;
    rt_bvh bvh;
    if (rt_bvh_init_scene(&bvh, s, NULL)) return;
    render_camera cam;
    rsm_receivers rcv;
    double *E[2] = {calloc(3 * (size_t)w * h, sizeof(double)), calloc(3 * (size_t)w * h, sizeof(double))};
    if (!camera_from_scene(s, -1, w, h, &cam) && !rsm_receivers_from_camera(s, &bvh, &cam, &rcv)) {
        double secs[2];
        for (int v = 0; v < 2; v++) {
            rsm_reference ref;
            double t0 = time_now_s();
            if (!rsm_reference_init(&ref, &(rsm_reference_desc){.scene = s, .bvh = &bvh, .cell_m = b->smoke ? 0.2 : 0.06, .visibility = v})) {
                rsm_reference_image(&ref, &rcv, E[v]);
                rsm_reference_finish(&ref);
            }
            secs[v] = time_now_s() - t0;
        }
        double sum[2][RSM_REGION_COUNT] = {{0}};
        for (size_t i = 0; i < (size_t)w * h; i++) {
            if (rcv.surface[i] < 0) continue;
            int r = rsm_region_of_surface(s, rcv.surface[i]);
            for (int v = 0; v < 2; v++)
                for (int c = 0; c < 3; c++) sum[v][r] += E[v][3 * i + c], sum[v][RSM_REGION_ALL] += E[v][3 * i + c];
        }
        bench_begin(b, "rsm.visibility");
        bench_param_str(b, "scene", label);
        bench_param_num(b, "width", w);
        bench_param_num(b, "height", h);
        bench_param_num(b, "reference_s", secs[0]);
        bench_param_num(b, "visibility_reference_s", secs[1]);
        json_key(b->json, "visible_over_ignored");
        json_object_begin(b->json);
        printf("  visibility %-12s tested / ignored:", label);
        for (int r = 0; r < RSM_REGION_COUNT; r++)
            if (sum[0][r] > 0) {
                json_knumber(b->json, rsm_region_names[r], sum[1][r] / sum[0][r]);
                printf(" %s %.3f", rsm_region_names[r], sum[1][r] / sum[0][r]);
            }
        printf("\n");
        json_object_end(b->json);
        bench_end(b);
        rsm_receivers_free(&rcv);
    }
    free(E[0]), free(E[1]);
    rt_bvh_finish(&bvh);
}

void bench_suite_rsm(bench *b)
{
    uint32_t w = b->width, h = b->height, stride = w >= 320 ? w / 160 : 1;
    double cell = b->smoke ? 0.12 : 0.04;
    scene scenes[3];
    const char *labels[3] = {"cornell", "cornell-open", "cornell-shared"};
    int count = 0;
    if (!scene_builtin("cornell", &scenes[count])) count++;
    if (!b->smoke && !scene_builtin("cornell-open", &scenes[count])) labels[count] = "cornell-open", count++;
    const char *shared = bench_shared(b, "cornell/cornell_box.gltf");
    if (shared && !b->smoke && !rsm_scene_shared_cornell(shared, &scenes[count])) labels[count] = "cornell-shared", count++;
    for (int i = 0; i < count; i++) {
        rsm_testbed t;
        if (rsm_testbed_init(&t, b->ctx, &scenes[i], w, h, stride, cell)) continue;
        printf("  reference %s: %.1f s (%ux%u, one receiver per %u x %u block)\n", labels[i], t.ref_s, w, h, stride, stride);
        measure_frame(b, &t, labels[i]);
        if (i == 0 || !b->smoke) {
            if (i == 0) sweeps(b, &t, labels[i]);
            else {
                rsm_settings d = defaults(b, w, h);
                measure_gather(b, &t, labels[i], "default", &d);
                d.rotate = true;
                measure_gather(b, &t, labels[i], "default", &d);
                measure_speedup(b, &t, labels[i], 160);
            }
            flicker(b, &t, labels[i]);
            uint8_t *mask = rsm_contact_mask(&scenes[i], &t.rcv, 0.05);
            if (mask) stability_case(b, &t, labels[i], "corners", mask, RSM_REGION_ALL);
            free(mask);
        }
        if (i == 0) resolutions(b, &t, labels[i]);
        rsm_testbed_finish(&t, b->ctx);
        visibility(b, &scenes[i], labels[i]);
    }
    for (int i = 0; i < count; i++) scene_free(&scenes[i]);
    // Grazing light and thin geometry.
    scene g;
    rsm_scene_grazing(&g, 5.0f);
    rsm_testbed t;
    if (!rsm_testbed_init(&t, b->ctx, &g, w, h, stride, cell)) {
        stability_case(b, &t, "grazing-5deg", "grazing", NULL, RSM_REGION_WALLS);
        rsm_testbed_finish(&t, b->ctx);
    }
    scene_free(&g);
    rsm_scene_thin(&g);
    if (!rsm_testbed_init(&t, b->ctx, &g, w, h, stride, cell)) {
        stability_case(b, &t, "thin", "thin", NULL, RSM_REGION_WALLS);
        rsm_testbed_finish(&t, b->ctx);
    }
    scene_free(&g);
}
