// Suite "rsm_clean": issue 14's clean-image metric. For each built-in box, the pixel-level relative RMS error of
// the indirect layer of an image (rsm_indirect_rel_rms) against the converged indirect layer of the same estimator
// (every texel, F = 1, the same RSM), over the pixels covered by geometry, next to the gather stage's wall time per
// submit (median). Rows:
//   rsm_clean.point   one setting: pattern, filter, N, r_max, F, sampling; its error against the converged image and
//                     its gather time (the gather stage alone, which includes the filter and flux passes when on)
//   rsm_clean.time_ratio  two settings' gather times, submitted alternately
// Nothing is asserted (tests/test_rsm.c asserts the default image's error bound on a smaller case).
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "harness.h"
#include "rsm_timing.h"
#include "image/envmap.h"
#include "passes/camera.h"
#include "support/rsm_eval.h"

typedef struct clean_bed {
    scene s;
    gpu_scene gs;
    gpu_environment env;
    image env_img;
    render_camera cam;
    rsm_frame converged;
    double converged_ms;
} clean_bed;

// The settings of the clean-image rows: the "today" (N 160, r_max 0.7, F 4, S 256, fixed pattern, no
// filter) unless a row says otherwise.
static rsm_settings today(const bench *b)
{
    return (rsm_settings){.width = b->width, .height = b->height, .rsm_size = b->smoke ? 64 : 256, .samples = 160,
                          .r_max = 0.7f, .indirect_scale = 1, .lowres = 4, .store_indirect = true,
                          .pattern = RSM_PATTERN_FIXED, .filter = RSM_FILTER_NONE,
                          .direct = {.shadow_size = b->smoke ? 256 : 1024, .pcf_radius = 1}};
}

static void bed_finish(bench *b, clean_bed *t)
{
    rsm_frame_free(&t->converged);
    if (t->gs.src) gpu_scene_destroy(b->ctx, &t->gs);
    gpu_environment_destroy(b->ctx, &t->env);
    image_free(&t->env_img);
    scene_free(&t->s);
}

// The scene on the GPU and its converged indirect layer (every texel at F = 1).
static bn_result bed_init(bench *b, const char *name, clean_bed *t)
{
    memset(t, 0, sizeof *t);
    bn_result r;
    if ((r = scene_builtin(name, &t->s))) return r;
    if (t->s.environment[0] && (r = envmap_open(t->s.environment, 256, &t->env_img))) goto fail;
    if ((r = camera_from_scene(&t->s, -1, b->width, b->height, &t->cam)) || (r = gpu_scene_create(b->ctx, &t->s, &t->gs)) ||
        (r = gpu_environment_create(b->ctx, t->env_img.px ? &t->env_img : NULL, 1.0f, &t->env)))
        goto fail;
    rsm_settings s = today(b);
    s.samples = 0, s.lowres = 1;
    rsm_renderer rr;
    if ((r = rsm_create(b->ctx, &t->gs, &s, &rr))) goto fail;
    r = rsm_frame_render(b->ctx, &rr, &t->gs, &t->env, &t->cam, &t->converged);
    t->converged_ms = t->converged.wall_ms;
    rsm_destroy(b->ctx, &rr);
    if (!r) return BN_OK;
fail:
    bed_finish(b, t);
    return r;
}

static void row_params(bench *b, const char *scene, const char *label, const rsm_settings *s)
{
    bench_param_str(b, "scene", scene);
    bench_param_str(b, "setting", label);
    bench_param_num(b, "width", s->width);
    bench_param_num(b, "height", s->height);
    bench_param_num(b, "rsm_size", s->rsm_size);
    bench_param_num(b, "samples", s->samples);
    bench_param_num(b, "r_max", s->r_max);
    bench_param_num(b, "lowres", s->lowres);
    json_kbool(b->json, "rotate", s->rotate);
    static const char *const patterns[] = {"default", "fixed", "rotated", "interleaved"};
    bench_param_str(b, "pattern", patterns[s->pattern]);
    bench_param_str(b, "filter", s->filter == RSM_FILTER_ATROUS ? "atrous" : s->filter == RSM_FILTER_NONE ? "none" : "default");
    bench_param_num(b, "filter_passes", s->filter == RSM_FILTER_ATROUS ? s->filter_passes : 0);
    bench_param_str(b, "sampling", s->sampling == RSM_SAMPLING_FLUX ? "flux" : s->sampling == RSM_SAMPLING_PATTERN ? "pattern" : "default");
}

static void point(bench *b, clean_bed *t, const char *scene, const char *label, const rsm_settings *s)
{
    gpu_context *ctx = b->ctx;
    rsm_renderer r;
    rsm_frame f = {0};
    const char *why = NULL;
    if (rsm_create(ctx, &t->gs, s, &r)) {
        why = "rsm_create failed";
    } else if (bench_fault("rsm_clean.point") || rsm_frame_render(ctx, &r, &t->gs, &t->env, &t->cam, &f)) {
        why = "the frame did not render";
        rsm_destroy(ctx, &r);
    }
    if (why) {
        bench_begin(b, "rsm_clean.point");
        row_params(b, scene, label, s);
        bench_failed(b, why);
        json_key(b->json, "rel_rms");
        json_null(b->json);
        bench_end(b);
        return;
    }
    double err = rsm_indirect_rel_rms(&f, &t->converged);
    uint32_t nonfinite = rsm_frame_nonfinite(&f);
    rsm_frame_free(&f);
    int frames = b->frames;
    double *wall = bn_xcalloc((size_t)frames, sizeof *wall);
    int n = bench_rsm_gather_times(ctx, &r, &t->cam, "bench.rsm_clean.gather", b->warmup, frames, wall);
    bench_begin(b, "rsm_clean.point");
    row_params(b, scene, label, s);
    if (n < frames) bench_failed(b, "a gather submit failed");
    bench_samples(b, "gather_wall_ms", wall, n);
    bench_param_num(b, "recomputed_fraction", r.recomputed_fraction);
    json_knumber(b->json, "rel_rms", err);
    json_kint(b->json, "nonfinite", nonfinite);
    bench_param_num(b, "converged_wall_ms", t->converged_ms);
    bench_end(b);
    bench_stats st;
    bench_stats_of(wall, n, &st);
    printf("  %-12s %-28s %ux%u S %u N %u r %.2f F %u: gather %7.2f ms (min %7.2f), relative RMS error %.4f\n", scene, label,
           s->width, s->height, s->rsm_size, s->samples, s->r_max, s->lowres, st.median, st.min, err);
    free(wall);
    rsm_destroy(ctx, &r);
}

// The gather time of two settings, submitted alternately (bench_rsm_time_pair): medians and their ratio B / A.
static void time_ratio(bench *b, clean_bed *t, const char *scene, const rsm_settings *sa, const rsm_settings *sb, const char *la,
                       const char *lb)
{
    bench_begin(b, "rsm_clean.time_ratio");
    bench_param_str(b, "scene", scene);
    bench_param_str(b, "a", la);
    bench_param_str(b, "b", lb);
    bench_stats st[2];
    int n;
    bool ok = bench_rsm_time_pair(b, &t->gs, &t->env, &t->cam, (const rsm_settings *const[2]){sa, sb}, "bench.rsm_clean.ratio",
                                  (const char *const[2]){"a_gather_wall_ms", "b_gather_wall_ms"}, st, &n);
    bench_end(b);
    if (ok)
        printf("  %-12s gather, alternated (%d each): %s %.2f ms (min %.2f), %s %.2f ms (min %.2f): %.2fx (min %.2fx)\n", scene, n, la,
               st[0].median, st[0].min, lb, st[1].median, st[1].min, st[1].median / st[0].median, st[1].min / st[0].min);
}

void bench_suite_rsm_clean(bench *b)
{
    static const char *const scenes[] = {"cornell", "cornell-open"};
    for (int i = 0; i < (b->smoke ? 1 : 2); i++) {
        clean_bed t;
        if (bed_init(b, scenes[i], &t)) {
            bench_begin(b, "rsm_clean.point");
            bench_param_str(b, "scene", scenes[i]);
            bench_failed(b, "the converged image did not render");
            json_key(b->json, "rel_rms");
            json_null(b->json);
            bench_end(b);
            continue;
        }
        printf("  converged %s: %.1f s (every texel, F = 1)\n", scenes[i], t.converged_ms / 1000);
        rsm_settings s = today(b);
        point(b, &t, scenes[i], "today: fixed pattern", &s);
        s.pattern = RSM_PATTERN_HASH;
        point(b, &t, scenes[i], "today: --rotate-pattern", &s);
        // The defaults since 2026-12-24 (docs/rsm.md, "Clean images"), and each part of them alone.
        rsm_settings d = today(b);
        d.samples = RSM_DEFAULT_SAMPLES, d.r_max = RSM_DEFAULT_RMAX, d.pattern = RSM_PATTERN_DEFAULT, d.filter = RSM_FILTER_DEFAULT;
        point(b, &t, scenes[i], "defaults", &d);
        // The metric's spread over the pattern's global rotation (the interleaved set is one of many as good).
        for (int k = 1; k <= (b->smoke ? 0 : 2); k++) {
            char label[64];
            rsm_settings o = d;
            o.rotation_turns = 0.25f * (float)k + 0.03f;
            snprintf(label, sizeof label, "defaults, offset %.2f turns", o.rotation_turns);
            point(b, &t, scenes[i], label, &o);
        }
        rsm_settings v = d;
        v.filter = RSM_FILTER_NONE;
        point(b, &t, scenes[i], "defaults, --filter none", &v);
        v = d, v.pattern = RSM_PATTERN_FIXED;
        point(b, &t, scenes[i], "defaults, --pattern fixed", &v);
        v = d, v.samples = s.samples, v.r_max = s.r_max;
        point(b, &t, scenes[i], "defaults at today's N and r_max", &v);
        for (uint32_t p = 1; p <= (b->smoke ? 0u : 3u); p += 2) {
            char label[64];
            v = d, v.filter_passes = p;
            snprintf(label, sizeof label, "defaults, --filter atrous:%u", p);
            point(b, &t, scenes[i], label, &v);
        }
        s.pattern = RSM_PATTERN_FIXED, s.rotate = false;
        time_ratio(b, &t, scenes[i], &s, &d, "today: fixed pattern", "defaults");
        v = d, v.lowres = 1;
        if (!b->smoke) point(b, &t, scenes[i], "defaults, --lowres 1", &v);
        // Flux importance sampling (docs/rsm.md, "Importance sampling"): the defaults with each sampling, and their
        // gather times alternated.
        rsm_settings pa = d, fl = d;
        pa.sampling = RSM_SAMPLING_PATTERN, fl.sampling = RSM_SAMPLING_FLUX;
        if (!b->smoke) point(b, &t, scenes[i], "defaults, --sampling pattern", &pa); // = "defaults" (RSM_DEFAULT_SAMPLING)
        point(b, &t, scenes[i], "defaults, --sampling flux", &fl);
        v = fl, v.filter = RSM_FILTER_NONE;
        point(b, &t, scenes[i], "--sampling flux, --filter none", &v);
        for (int k = 1; k <= (b->smoke ? 0 : 2); k++) {
            char label[64];
            v = fl, v.rotation_turns = 0.25f * (float)k + 0.03f, v.jitter_turns = 0.5f * v.rotation_turns;
            snprintf(label, sizeof label, "--sampling flux, offset %.2f turns", v.rotation_turns);
            point(b, &t, scenes[i], label, &v);
        }
        time_ratio(b, &t, scenes[i], &pa, &fl, "--sampling pattern", "--sampling flux");
        bed_finish(b, &t);
    }
}
