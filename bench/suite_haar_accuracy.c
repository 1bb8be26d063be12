// Suite "haar_accuracy": issue 10's comparison of SH and Haar relighting on prt-object under the generated sky with
// its sun (docs/wavelets.md "Against SH and the path tracer"). Every point renders the same scene, bake mesh (the
// bakes' default subdivision; none in --smoke), camera and size, and is compared with one path-traced reference
// (--bounces 0: the direct light of the map, what shadowed transport is) by the metric of prt.accuracy: the
// relative RMS error over the geometry's pixels with the reference's noise removed (metrics_rel_rms_denoised, its
// standard error from the reference's per-pixel variance; an error within 2 sigma of 0 is written as null with its
// upper bound).
//   haar_accuracy.point   SH shadowed per vertex at orders 1 .. 10 (one bake at order 10 serves all: its first
//                         order^2 coefficients), and Haar shadowed at R = 32 with K in {6, 12, 24, 61, 150, 614,
//                         1536, 6144} by the area rule, plus the magnitude and transport rules at K = 61 and 614.
//                         Per point: lighting terms (order^2, or K), the error, transport bytes per vertex (SH:
//                         order^2 x 4 x channels as the frame reads them; Haar: prt_haar_bytes_per_vertex, the
//                         whole stored row, the same for every K: K selects lighting terms, not transport), and
//                         the median wall time per submit of repeated frames after a warm-up: for SH the frame
//                         with its lighting projected once before (excluded); for Haar "steady" (the lighting
//                         buffers reused: the sparse products and the draw) and "redo" (each frame resamples,
//                         transforms and selects again: prt_haar_renderer_invalidate before it).
// Charts: haar-error-terms, haar-error-time, haar-error-bytes (chart.h; log-log). Timings are reported, never
// asserted. --smoke: SH orders 1 and 3, Haar K 6 and 61 at R = 8 (area rule), 32 spp reference.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "harness.h"
#include "prt_accuracy.h"
#include "image/envmap.h"
#include "image/metrics.h"
#include "passes/path.h"
#include "passes/prt_bake.h"
#include "passes/prt_haar_bake.h"
#include "passes/prt_haar_render.h"
#include "rt/bvh.h"
#include "scene/build.h"

static double median_of(double *v, int n)
{
    bench_stats st;
    bench_stats_of(v, n, &st);
    return st.median;
}

// Writes the row, prints it and adds it to the three charts.
static void acc_write(bench *b, const acc_point *p, const char *why)
{
    bool failed = why || !isfinite(p->e) || !isfinite(p->ms);
    bool resolved = !failed && p->e > 2 * p->sigma;
    double upper = p->e + 2 * (isfinite(p->sigma) ? p->sigma : 0);
    bool haar = !strcmp(p->method, "haar");
    bench_begin(b, "haar_accuracy.point");
    bench_param_str(b, "scene", "prt-object");
    bench_param_str(b, "map", "sky");
    bench_param_str(b, "method", p->method);
    if (haar) bench_param_str(b, "rule", p->rule), bench_param_num(b, "terms", p->terms);
    else bench_param_num(b, "order", p->order);
    bench_param_num(b, "lighting_terms", p->terms);
    bench_param_num(b, "transport_bytes_per_vertex", p->bytes);
    bench_param_num(b, "width", b->width);
    bench_param_num(b, "height", b->height);
    if (failed) bench_failed(b, why ? why : "the time or the error could not be measured");
    bench_param_num(b, "wall_median_ms", failed ? NAN : p->ms);
    bench_param_str(b, "time_includes", haar ? "steady frame: lighting buffers reused (sparse products + draw)"
                                             : "frame: shade + draw; the lighting projection done once before, excluded");
    if (haar) bench_param_num(b, "redo_wall_median_ms", failed ? NAN : p->redo_ms);
    if (haar) bench_param_str(b, "redo_includes", "frame that redoes the lighting: resample, transform, select, products, draw");
    json_kint(b->json, "timed_runs", b->frames);
    bench_param_num(b, "relative_rms_error", resolved ? p->e : NAN);
    bench_param_num(b, "relative_rms_error_sigma", failed ? NAN : p->sigma);
    json_kbool(b->json, "error_resolved", resolved);
    bench_param_num(b, "relative_rms_error_upper", failed ? NAN : upper);
    bench_end(b);
    if (failed) return;
    char label[24], series[64];
    double y = resolved ? p->e : upper;
    if (haar) snprintf(label, sizeof label, "K=%u%s", p->terms, resolved ? "" : " <=");
    else snprintf(label, sizeof label, "L=%d%s", p->order, resolved ? "" : " <=");
    if (haar) snprintf(series, sizeof series, "Haar R %u, %s rule", p->cube, p->rule);
    else snprintf(series, sizeof series, "SH shadowed, per vertex");
    bench_chart_point(b, BENCH_CHART_HAAR_ERROR_TERMS, series, label, p->terms, y);
    bench_chart_point(b, BENCH_CHART_HAAR_ERROR_BYTES, series, label, p->bytes, y);
    bool area = !haar || !strcmp(p->rule, "area");
    if (area) { // the time chart: the area rule's two frames next to SH (the other rules cost the same products)
        bench_chart_point(b, BENCH_CHART_HAAR_ERROR_TIME, haar ? "Haar area, steady frame (lighting reused)" : "SH frame (projection excluded)",
                          label, p->ms, y);
        if (haar) bench_chart_point(b, BENCH_CHART_HAAR_ERROR_TIME, "Haar area, frame redoing the lighting", label, p->redo_ms, y);
    }
    printf("  haar_accuracy %-4s %-9s terms %5u %8.0f B/vertex: %8.3f ms", p->method, haar ? p->rule : "", p->terms, p->bytes, p->ms);
    if (haar) printf(" (redo %8.3f ms)", p->redo_ms);
    if (resolved) printf(", error %.4f +- %.4f\n", p->e, p->sigma);
    else printf(", error below the reference's noise: <= %.4f\n", upper);
}

double acc_time(bench *b, acc_rec_fn rec, void *r, acc_bed *bed, bool redo)
{
    double *wall = calloc((size_t)b->frames, sizeof *wall);
    int n = 0;
    for (int f = 0; f < b->warmup + b->frames; f++) {
        VkCommandBuffer cmd = gpu_cmd_begin(b->ctx, "bench.haar_accuracy");
        rec(b, cmd, r, bed, redo);
        double ms;
        if (gpu_cmd_submit_wait(b->ctx, cmd, &ms)) break;
        if (f >= b->warmup) wall[n++] = ms;
    }
    double m = n == b->frames ? median_of(wall, n) : NAN;
    free(wall);
    return m;
}

void acc_error(const acc_bed *bed, gpu_image *hdr, bench *b, acc_point *p)
{
    image img;
    p->e = p->sigma = NAN;
    if (image_alloc(&img, b->width, b->height, "haar_accuracy frame")) return;
    if (!bench_fault("haar_accuracy") && !gpu_image_readback(b->ctx, hdr, 0, img.px, (size_t)b->width * b->height * 16))
        p->e = metrics_rel_rms_denoised(&img, &bed->ref, bed->var, bed->mask, &p->sigma);
    image_free(&img);
}

static void sh_rec(bench *b, VkCommandBuffer cmd, void *r, acc_bed *bed, bool redo)
{
    (void)redo;
    prt_renderer *pr = r;
    gpu_timer_frame_begin(b->ctx, &pr->timer, cmd);
    prt_record(b->ctx, cmd, pr, &bed->gs, &bed->env, &bed->cam);
}

static void sh_point(bench *b, acc_bed *bed, const prt_data *d, int order)
{
    acc_point p = {.method = "sh", .order = order, .terms = (uint32_t)(order * order), .ms = NAN, .redo_ms = NAN, .e = NAN};
    p.bytes = (double)order * order * 4 * d->channels;
    sh_coeffs map, light;
    prt_renderer r;
    const double id[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    if (prt_lighting_project(b->ctx, &bed->env, order, &map) ||
        prt_renderer_create(b->ctx, d, &(prt_render_settings){.width = b->width, .height = b->height, .order = order, .timer_slots = 1}, &r)) {
        acc_write(b, &p, "the SH renderer could not be made");
        return;
    }
    prt_lighting_prepare(&map, id, NULL, &light);
    prt_renderer_set_lighting(&r, &light);
    p.ms = acc_time(b, sh_rec, &r, bed, false);
    if (isfinite(p.ms)) acc_error(bed, &r.hdr, b, &p);
    acc_write(b, &p, isfinite(p.ms) ? NULL : "a frame's submit failed");
    prt_renderer_destroy(b->ctx, &r);
}

static void haar_rec(bench *b, VkCommandBuffer cmd, void *r, acc_bed *bed, bool redo)
{
    prt_haar_renderer *hr = r;
    if (redo) prt_haar_renderer_invalidate(hr);
    gpu_timer_frame_begin(b->ctx, &hr->light_pass.timer, cmd);
    gpu_timer_frame_begin(b->ctx, &hr->base.timer, cmd);
    prt_haar_record(b->ctx, cmd, hr, &bed->gs, &bed->env, &bed->cam, NULL);
}

static void haar_point(bench *b, acc_bed *bed, const prt_haar_data *d, basis_select_rule rule, uint32_t k)
{
    acc_point p = {.method = "haar", .rule = basis_select_name(rule), .terms = k, .cube = d->settings.cube_size, .ms = NAN, .redo_ms = NAN, .e = NAN};
    p.bytes = prt_haar_bytes_per_vertex(d);
    prt_haar_renderer r;
    prt_haar_render_settings s = {.base = {.width = b->width, .height = b->height, .timer_slots = 1}, .terms = k, .rule = rule};
    if (prt_haar_renderer_create(b->ctx, d, &s, &r)) {
        acc_write(b, &p, "the Haar renderer could not be made");
        return;
    }
    p.ms = acc_time(b, haar_rec, &r, bed, false);
    if (isfinite(p.ms)) acc_error(bed, &r.base.hdr, b, &p);
    p.redo_ms = acc_time(b, haar_rec, &r, bed, true);
    acc_write(b, &p, isfinite(p.ms) && isfinite(p.redo_ms) ? NULL : "a frame's submit failed");
    prt_haar_renderer_destroy(b->ctx, &r);
}

bn_result acc_reference(bench *b, const scene *s, const image *env_img, uint32_t spp, acc_bed *bed)
{
    path_tracer pt;
    bn_result r = path_tracer_create(b->ctx, s, env_img, &bed->cam, &(path_settings){.bounces = 0, .seed = 1, .env_scale = 1}, &pt);
    if (r) return r;
    double t0 = time_now_s();
    if (!(r = path_tracer_add_samples(b->ctx, &pt, spp))) r = path_tracer_read(b->ctx, &pt, &bed->ref, &bed->var);
    path_tracer_destroy(b->ctx, &pt);
    if (r) return r;
    printf("  reference (%s): path tracer, --bounces 0, %u spp, %ux%u (%.1f s)\n", s->name, spp, b->width, b->height, time_now_s() - t0);
    bed->mask = calloc((size_t)b->width * b->height, 1);
    rt_bvh bvh;
    if ((r = rt_bvh_init_scene(&bvh, s, NULL))) return r;
    for (uint32_t y = 0; y < b->height; y++)
        for (uint32_t x = 0; x < b->width; x++) {
            vec3 o, dir;
            rt_hit h;
            camera_pixel_ray(&bed->cam, x + 0.5f, y + 0.5f, &o, &dir);
            bed->mask[(size_t)y * b->width + x] = rt_closest_hit(&bvh, o, dir, 0, INFINITY, &h);
        }
    rt_bvh_finish(&bvh);
    return BN_OK;
}

void bench_suite_haar_accuracy(bench *b)
{
    image env_img = {0};
    scene po;
    acc_bed bed = {0};
    prt_data d = {0};
    prt_haar_data hd = {0};
    if (envmap_open("sky", b->smoke ? 128 : 1024, &env_img)) return;
    if (scene_builtin("prt-object", &po) != BN_OK) {
        image_free(&env_img);
        return;
    }
    camera_from_scene(&po, -1, b->width, b->height, &bed.cam);
    bool have_gs = gpu_scene_create(b->ctx, &po, &bed.gs) == BN_OK;
    bool have_env = have_gs && gpu_environment_create(b->ctx, &env_img, 1.0f, &bed.env) == BN_OK;
    prt_settings st;
    prt_settings_default(&st, PRT_SHADOWED);
    st.order = b->smoke ? 3 : 10, st.rays = b->smoke ? 64 : 1024, st.max_edge_m = b->smoke ? 0 : -1;
    prt_haar_settings hs;
    prt_haar_settings_default(&hs, PRT_SHADOWED);
    hs.cube_size = b->smoke ? 8 : 32, hs.max_edge_m = st.max_edge_m;
    // The reference's noise must stay below the smallest errors it resolves (the sun makes it noisy): 32 spp in
    // the smoke run (orders 1, 3 and K 6, 61 err by several %), 4096 in the full one (as docs/wavelets.md's
    // table); the rows say when an error is not resolved.
    if (!have_env || acc_reference(b, &po, &env_img, b->smoke ? 32 : 4096, &bed) ||
        prt_bake_scene(b->ctx, &po, &st, &(prt_bake_desc){.quiet = true}, &d, NULL) ||
        prt_haar_bake_scene(b->ctx, &po, &hs, &(prt_haar_bake_desc){.quiet = true}, &hd, NULL)) {
        bench_begin(b, "haar_accuracy.point");
        bench_failed(b, "the scene, map, reference or a bake could not be made");
        bench_end(b);
    } else {
        for (int order = 1; order <= st.order; order += b->smoke ? 2 : 1) sh_point(b, &bed, &d, order);
        static const uint32_t ks[] = {6, 12, 24, 61, 150, 614, 1536, 6144}, smoke_ks[] = {6, 61};
        int nk = b->smoke ? 2 : 8;
        for (int i = 0; i < nk; i++) haar_point(b, &bed, &hd, BASIS_SELECT_AREA, b->smoke ? smoke_ks[i] : ks[i]);
        if (!b->smoke)
            for (int i = 0; i < 2; i++) {
                haar_point(b, &bed, &hd, BASIS_SELECT_MAGNITUDE, i ? 614 : 61);
                haar_point(b, &bed, &hd, BASIS_SELECT_TRANSPORT, i ? 614 : 61);
            }
    }
    prt_haar_data_free(&hd);
    prt_data_free(&d);
    image_free(&bed.ref);
    free(bed.var);
    free(bed.mask);
    if (have_env) gpu_environment_destroy(b->ctx, &bed.env);
    if (have_gs) gpu_scene_destroy(b->ctx, &bed.gs);
    scene_free(&po);
    image_free(&env_img);
}
