// Suite "prt": precomputed radiance transfer (passes/prt_bake.h, passes/prt_render.h, docs/prt.md).
//   prt.bake        bake time and rays per second against vertex count (procedural torus knots on a floor, ~1k to
//                   ~1M vertices; fewer rays per vertex on the biggest so that each stays under a minute), order and
//                   rays per vertex (prt-object), and the shared Suzanne at order 5 with 1024 rays (issue 5's target);
//                   all on the GPU path, then (appended rows, bake_path "cpu") Suzanne and prt-object on the CPU path
//   prt.frame       PRT frame cost per vertex and per pixel against order, next to the plain raster frame of the
//                   same scene and size (warm-up, then N frames; medians of wall time per submit and GPU scopes)
//   prt.cache       transport bytes per vertex, file size, and the compact (f16) encoding's error
//   prt.accuracy    error against time for the environment light of prt-object under the sun-less sky: PRT per vertex
//                   and per pixel at orders 1 .. 8, the raster renderer's unshadowed SH irradiance, and the path
//                   tracer itself at 1 .. 64 spp, all against a path-traced reference (--bounces 0) of the same scene,
//                   camera and size; the chart prt-error-time (chart.h)
// Timings are reported, never asserted.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "core/util.h"
#include "harness.h"
#include "image/envmap.h"
#include "image/metrics.h"
#include "passes/path.h"
#include "passes/prt_bake.h"
#include "passes/prt_render.h"
#include "passes/raster.h"
#include "rt/bvh.h"
#include "scene/build.h"

static void knot_scene(uint32_t segments, uint32_t sides, scene *out)
{
    scene_builder b;
    scene_builder_init(&b, "prt-bench-knot");
    scene_material knot = scene_material_diffuse("knot", 0.8f, 0.8f, 0.8f), ground = scene_material_diffuse("ground", 0.5f, 0.5f, 0.5f);
    int k = scene_builder_add_material(&b, &knot), g = scene_builder_add_material(&b, &ground);
    scene_builder_add_quad(&b, "ground", g, v3(-3, 0, 3), v3(6, 0, 0), v3(0, 0, -6), 8, 8);
    mat4 upright = m4_mul(m4_translate(v3(0, 0.95f, 0)), m4_rotate_axis(v3(1, 0, 0), (float)(M_PI / 2)));
    scene_builder_add_torus_knot(&b, "knot", k, upright, 2, 3, 0.25f, 0.1f, segments, sides);
    scene_camera cam = scene_camera_look_at("front", v3(0, 1.3f, 3.2f), v3(0, 0.85f, 0), v3(0, 1, 0), 0.7f, 0.05f, 50.0f);
    scene_builder_add_camera(&b, &cam);
    scene_builder_finish(&b, out);
}

static void bake_one(bench *b, const char *label, const scene *s, prt_transport t, int order, uint32_t rays, int bounces, prt_bake_path path)
{
    prt_settings st;
    prt_settings_default(&st, t);
    st.order = order, st.rays = rays, st.max_edge_m = 0;
    if (bounces >= 0) st.bounces = bounces;
    int reps = b->smoke ? 1 : 3;
    double wall[3], passes[3];
    prt_bake_stats stats = {0};
    uint32_t vertices = 0;
    int n = 0;
    for (int i = 0; i < reps; i++) {
        prt_data d;
        if (prt_bake_scene(b->ctx, s, &st, &(prt_bake_desc){.path = path}, &d, &stats)) break;
        wall[n] = stats.total_s * 1e3, passes[n] = stats.passes_s * 1e3;
        vertices = d.mesh.vertex_count;
        n++;
        prt_data_free(&d);
    }
    bench_stats ps, ws;
    double copy[3];
    memcpy(copy, passes, sizeof copy);
    bench_stats_of(copy, n, &ps);
    memcpy(copy, wall, sizeof copy);
    bench_stats_of(copy, n, &ws);
    bench_begin(b, "prt.bake");
    bench_param_str(b, "scene", label);
    bench_param_str(b, "transport", prt_transport_name(t));
    bench_param_num(b, "order", order);
    bench_param_num(b, "bounces", st.bounces);
    bench_param_num(b, "rays_per_vertex", rays);
    bench_param_str(b, "bake_path", prt_bake_path_name(path));
    if (n < reps) bench_failed(b, "a bake failed"), n = 0, ps.median = ws.median = NAN;
    bench_param_num(b, "vertices", n ? vertices : NAN);
    bench_param_num(b, "triangles", s->index_count / 3);
    bench_param_num(b, "rays", (double)stats.rays);
    bench_param_num(b, "device_bytes", (double)stats.device_bytes);
    bench_param_num(b, "pipelines_ms", stats.pipelines_s * 1e3);
    bench_param_num(b, "rays_per_s_median", ps.median > 0 ? stats.rays / (ps.median * 1e-3) : NAN);
    bench_param_num(b, "threads", path == PRT_BAKE_CPU ? stats.threads : 0);
    bench_samples(b, "bake_ms", wall, n);
    bench_samples(b, "passes_ms", passes, n);
    bench_end(b);
    printf("  bake %-14s %-14s order %d, %4u rays, %s path: %8u vertices, median %9.1f ms (passes %.1f ms), %6.2f M rays/s\n", label,
           prt_transport_name(t), order, rays, path == PRT_BAKE_CPU ? "CPU" : "GPU", vertices, ws.median, ps.median,
           ps.median > 0 ? stats.rays / (ps.median * 1e-3) / 1e6 : NAN);
}

// The row of frames whose renderer could not be set up.
static void frames_failed(bench *b, const char *label, const char *method, int order)
{
    bench_begin(b, "prt.frame");
    bench_param_str(b, "scene", label);
    bench_param_str(b, "method", method);
    if (order) bench_param_num(b, "order", order);
    bench_failed(b, "setting up the renderer failed");
    json_key(b->json, "wall_ms");
    json_null(b->json);
    bench_end(b);
}

// Raster frames of the scene: the plain cost PRT is compared with.
// The raster frame of the same scene; *last (when not NULL) gets the last frame's image.
static double raster_frames(bench *b, const scene *s, const image *env_img, const char *label, image *last)
{
    gpu_context *ctx = b->ctx;
    gpu_scene gs;
    gpu_environment env;
    raster_renderer rr;
    double median = NAN;
    bool ran = false;
    if (last) *last = (image){0};
    if (gpu_scene_create(ctx, s, &gs)) goto out;
    if (gpu_environment_create(ctx, env_img, 1.0f, &env)) goto out_scene;
    raster_settings rs = {.width = b->width, .height = b->height, .shadow_size = b->smoke ? 256 : 1024, .pcf_radius = 1};
    if (raster_create(ctx, &gs, &rs, &rr)) goto out_env;
    render_camera cam;
    camera_from_scene(s, -1, b->width, b->height, &cam);
    int total = b->warmup + b->frames;
    double *wall = calloc((size_t)total, sizeof *wall);
    // Two references: the whole raster frame (shadow maps, G-buffer, deferred lighting), and the G-buffer draw
    // alone, the plain cost of drawing the mesh.
    for (int kind = 0; kind < 2; kind++) {
        int n = 0;
        for (int f = 0; f < total; f++) {
            VkCommandBuffer cmd = gpu_cmd_begin(ctx, "bench.prt.raster");
            gpu_timer_frame_begin(ctx, &rr.timer, cmd);
            if (kind == 0) {
                raster_record(ctx, cmd, &rr, &gs, &env, &cam);
            } else {
                gpu_frame frame;
                raster_frame_uniforms(&cam, &env, 0, 0, &rs, &frame);
                vkCmdUpdateBuffer(cmd, rr.frame_ubo.buffer, 0, sizeof frame, &frame);
                gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT,
                                   VK_ACCESS_2_UNIFORM_READ_BIT);
                gbuffer_record(ctx, cmd, &rr.gb, &gs, &rr.frame_ubo);
            }
            double ms;
            if (gpu_cmd_submit_wait(ctx, cmd, &ms)) break;
            gpu_timer_collect(ctx, &rr.timer);
            if (f >= b->warmup) wall[n++] = ms;
        }
        bench_begin(b, "prt.frame");
        bench_param_str(b, "scene", label);
        bench_param_str(b, "method", kind ? "raster.gbuffer" : "raster");
        bench_param_num(b, "width", b->width);
        bench_param_num(b, "height", b->height);
        bench_param_num(b, "vertices", s->vertex_count);
        if (n < b->frames) bench_failed(b, "a frame's submit failed"), n = 0;
        bench_samples(b, "wall_ms", wall, n);
        bench_end(b);
        bench_stats st;
        bench_stats_of(wall, n, &st);
        if (kind == 0) median = st.median;
        printf("  frame %-14s %-19s %5ux%-4u wall median %8.3f ms\n", label, kind ? "raster G-buffer only" : "raster", b->width,
               b->height, st.median);
    }
    free(wall);
    ran = true;
    if (last && isfinite(median) && image_alloc(last, b->width, b->height, "raster frame") == BN_OK &&
        (bench_fault("prt.accuracy") || gpu_image_readback(ctx, &rr.hdr, 0, last->px, (size_t)b->width * b->height * 16)))
        image_free(last);
    raster_destroy(ctx, &rr);
out_env:
    gpu_environment_destroy(ctx, &env);
out_scene:
    gpu_scene_destroy(ctx, &gs);
out:
    if (!ran) frames_failed(b, label, "raster", 0);
    return median;
}

// PRT frames at `order`; returns the median wall time, *last (when not NULL) gets the last frame's image.
static double prt_frames(bench *b, const scene *s, const image *env_img, const prt_data *d, const char *label, prt_shading shading,
                         int order, double raster_ms, image *last)
{
    double median = NAN;
    gpu_context *ctx = b->ctx;
    gpu_scene gs;
    gpu_environment env;
    prt_renderer pr;
    bool ran = false;
    if (last) *last = (image){0};
    if (gpu_scene_create(ctx, s, &gs)) goto out;
    if (gpu_environment_create(ctx, env_img, 1.0f, &env)) goto out_scene;
    sh_coeffs map, light;
    if (prt_lighting_project(ctx, &env, order, &map)) goto out_env;
    double R[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    prt_lighting_prepare(&map, R, NULL, &light);
    if (prt_renderer_create(ctx, d, &(prt_render_settings){.width = b->width, .height = b->height, .shading = shading, .order = order,
                                                           .timer_slots = 1}, &pr))
        goto out_env;
    prt_renderer_set_lighting(&pr, &light);
    render_camera cam;
    camera_from_scene(s, -1, b->width, b->height, &cam);
    int total = b->warmup + b->frames, n = 0;
    double *wall = calloc((size_t)total, sizeof *wall), *gpu[PRT_SCOPE_COUNT];
    for (int i = 0; i < PRT_SCOPE_COUNT; i++) gpu[i] = calloc((size_t)total, sizeof(double));
    for (int f = 0; f < total; f++) {
        VkCommandBuffer cmd = gpu_cmd_begin(ctx, "bench.prt");
        gpu_timer_frame_begin(ctx, &pr.timer, cmd);
        prt_record(ctx, cmd, &pr, &gs, &env, &cam);
        double ms;
        if (gpu_cmd_submit_wait(ctx, cmd, &ms)) break;
        gpu_timer_collect(ctx, &pr.timer);
        if (f < b->warmup) continue;
        wall[n] = ms;
        for (int i = 0; i < PRT_SCOPE_COUNT; i++) gpu[i][n] = gpu_timer_ms(&pr.timer, i);
        n++;
    }
    if (n < b->frames) n = 0; // a failed submit: the row says so, its times null
    bench_stats st;
    double *copy = calloc((size_t)(n ? n : 1), sizeof *copy);
    memcpy(copy, wall, (size_t)n * sizeof *copy);
    bench_stats_of(copy, n, &st);
    free(copy);
    bench_begin(b, "prt.frame");
    bench_param_str(b, "scene", label);
    bench_param_str(b, "method", "prt");
    bench_param_str(b, "transport", prt_transport_name(d->settings.transport));
    bench_param_str(b, "shading", prt_shading_name(shading));
    bench_param_num(b, "order", order);
    bench_param_num(b, "width", b->width);
    bench_param_num(b, "height", b->height);
    bench_param_num(b, "vertices", d->mesh.vertex_count);
    if (!n) bench_failed(b, "a frame's submit failed");
    bench_param_num(b, "raster_wall_median_ms", raster_ms);
    bench_param_num(b, "ratio_to_raster", st.median / raster_ms);
    bench_samples(b, "wall_ms", wall, n);
    json_key(b->json, "gpu_ms");
    json_object_begin(b->json);
    for (int i = 0; i < PRT_SCOPE_COUNT; i++) bench_samples(b, prt_scope_names[i], gpu[i], n);
    json_object_end(b->json);
    bench_end(b);
    printf("  frame %-14s prt %-6s order %2d %5ux%-4u wall median %8.3f ms (%.2fx raster)\n", label, prt_shading_name(shading), order,
           b->width, b->height, st.median, st.median / raster_ms);
    for (int i = 0; i < PRT_SCOPE_COUNT; i++) free(gpu[i]);
    free(wall);
    median = st.median;
    ran = true;
    if (last && n && image_alloc(last, b->width, b->height, "prt frame") == BN_OK &&
        (bench_fault("prt.accuracy") || gpu_image_readback(ctx, &pr.hdr, 0, last->px, (size_t)b->width * b->height * 16)))
        image_free(last);
    prt_renderer_destroy(ctx, &pr);
out_env:
    gpu_environment_destroy(ctx, &env);
out_scene:
    gpu_scene_destroy(ctx, &gs);
out:
    if (!ran) frames_failed(b, label, "prt", order);
    return median;
}

// Per encoding: the file's size and the round trip's error (written, read back, compared). A write or read-back
// that fails gives a row marked failed with null sizes and errors (fault point "prt.cache": the read-back).
static void cache_sizes(bench *b, const scene *s, const char *label, const prt_data *d)
{
    char path[512];
    snprintf(path, sizeof path, "/tmp/bounce-bench-prt-%d.prt", (int)getpid());
    prt_data copy = *d;
    for (int e = 0; e < PRT_ENCODING_COUNT; e++) {
        copy.settings.encoding = (prt_encoding)e;
        double worst_rel = NAN, rms = NAN, bytes = NAN;
        prt_data back;
        char why[256] = "", failure[1024] = "";
        size_t nd = (size_t)d->mesh.vertex_count * prt_diffuse_floats(d->settings.order, d->channels);
        if (prt_cache_write(path, &copy, true)) {
            snprintf(failure, sizeof failure, "writing %s failed", path);
        } else {
            FILE *f = fopen(path, "rb");
            if (f && fseek(f, 0, SEEK_END) == 0) bytes = (double)ftell(f);
            if (f) fclose(f);
            prt_cache_status st = PRT_CACHE_CORRUPT;
            if (bench_fault("prt.cache")) snprintf(why, sizeof why, "fault injected by BOUNCE_BENCH_FAULT");
            else st = prt_cache_read(path, s, &copy.settings, &back, why, sizeof why);
            if (st != PRT_CACHE_OK) {
                snprintf(failure, sizeof failure, "reading %s back failed%s%s", path, why[0] ? ": " : "", why);
            } else {
                double largest = 0, sq = 0;
                for (size_t i = 0; i < nd; i++) largest = fmax(largest, fabs(d->diffuse[i]));
                worst_rel = 0;
                for (size_t i = 0; i < nd; i++) {
                    double err = fabs(back.diffuse[i] - d->diffuse[i]);
                    worst_rel = fmax(worst_rel, err / largest);
                    sq += err * err;
                }
                rms = sqrt(sq / nd);
                prt_data_free(&back);
            }
        }
        size_t per_vertex = prt_data_bytes_per_vertex(&copy.settings);
        double reference = (double)d->settings.order * d->settings.order * 3 * 4;
        bench_begin(b, "prt.cache");
        bench_param_str(b, "scene", label);
        bench_param_str(b, "encoding", prt_encoding_name((prt_encoding)e));
        bench_param_str(b, "transport", prt_transport_name(d->settings.transport));
        bench_param_num(b, "order", d->settings.order);
        bench_param_num(b, "vertices", d->mesh.vertex_count);
        if (failure[0]) bench_failed(b, failure);
        bench_param_num(b, "file_bytes", bytes);
        bench_param_num(b, "transport_bytes_per_vertex", (double)per_vertex);
        bench_param_num(b, "reference_bytes_per_vertex", reference); // L^2 x 3 x 4 (issue 5's yardstick)
        bench_param_num(b, "max_error_of_largest", worst_rel);       // f32: exactly 0 (a lossless round trip)
        bench_param_num(b, "rms_error", rms);
        bench_end(b);
        printf("  cache %-14s %s order %d: %.0f bytes, %zu B/vertex of transport (L^2 x 3 x 4 = %.0f), max error %.2g of the largest\n",
               label, prt_encoding_name((prt_encoding)e), d->settings.order, bytes, per_vertex, reference, worst_rel);
    }
    unlink(path);
}

// The reference of prt.accuracy: the path tracer's direct environment light (--bounces 0: what shadowed transport
// is), its per-pixel variance, and the pixels that see geometry (a ray cast through each pixel centre).
typedef struct accuracy_ref {
    image mean;
    float *var;
    uint8_t *mask;
} accuracy_ref;

// Relative RMS error over the geometry's pixels with the reference's noise removed (image/metrics.h), and its
// standard error.
typedef struct accuracy_err {
    double e, sigma;
} accuracy_err;

static accuracy_err accuracy_error(const image *img, const accuracy_ref *ref)
{
    accuracy_err r;
    r.e = metrics_rel_rms_denoised(img, &ref->mean, ref->var, ref->mask, &r.sigma);
    return r;
}

static bn_result path_image(bench *b, const scene *s, const image *env_img, const render_camera *cam, uint32_t spp, uint64_t seed,
                            image *mean, float **var, double *ms)
{
    path_tracer pt;
    bn_result r = path_tracer_create(b->ctx, s, env_img, cam, &(path_settings){.bounces = 0, .seed = seed, .env_scale = 1}, &pt);
    if (r) return r;
    double t0 = time_now_s();
    if (!(r = path_tracer_add_samples(b->ctx, &pt, spp))) {
        *ms = 1e3 * (time_now_s() - t0);
        r = path_tracer_read(b->ctx, &pt, mean, var);
    }
    path_tracer_destroy(b->ctx, &pt);
    return r;
}

// One point of the error-against-time chart. `ms` is the median of `runs` timed runs after a warm-up, and
// `includes` says what each run's time covers; NAN ms or e: the measurement failed (`why`). An error within two
// standard errors of 0 cannot be told apart from the reference's noise: it is written as null with its upper bound
// (e + 2 sigma), and charted at that bound with the label marked "<=".
static void accuracy_point(bench *b, const char *method, int order, uint32_t spp, double ms, int runs, const char *includes,
                           accuracy_err err, const char *why, const char *series, const char *point)
{
    const char *label = "prt-object";
    bool failed = why || !isfinite(ms) || !isfinite(err.e);
    bool resolved = !failed && err.e > 2 * err.sigma;
    double upper = err.e + 2 * (isfinite(err.sigma) ? err.sigma : 0);
    bench_begin(b, "prt.accuracy");
    bench_param_str(b, "scene", label);
    bench_param_str(b, "map", "sky:sun=0");
    bench_param_str(b, "method", method);
    if (order) bench_param_num(b, "order", order);
    if (spp) bench_param_num(b, "spp", spp);
    bench_param_num(b, "width", b->width);
    bench_param_num(b, "height", b->height);
    if (failed) bench_failed(b, why ? why : "the time or the error could not be measured");
    bench_param_num(b, "wall_median_ms", failed ? NAN : ms);
    json_kint(b->json, "timed_runs", runs);
    bench_param_str(b, "time_includes", includes);
    bench_param_num(b, "relative_rms_error", resolved ? err.e : NAN);
    bench_param_num(b, "relative_rms_error_sigma", failed ? NAN : err.sigma);
    json_kbool(b->json, "error_resolved", resolved);
    bench_param_num(b, "relative_rms_error_upper", failed ? NAN : upper);
    bench_end(b);
    if (failed) return;
    char pl[24];
    snprintf(pl, sizeof pl, "%s%s", point, resolved ? "" : " <=");
    bench_chart_point(b, BENCH_CHART_PRT_ERROR_TIME, series, pl, ms, resolved ? err.e : upper);
    if (resolved) printf("  accuracy %-12s %-34s %-8s: %9.2f ms (median of %d), error %.4f +- %.4f\n", label, series, point, ms, runs, err.e, err.sigma);
    else printf("  accuracy %-12s %-34s %-8s: %9.2f ms (median of %d), error below the reference's noise: <= %.4f\n", label, series, point,
                ms, runs, upper);
}

// The median of v[0..n) (reorders v).
static double median_of(double *v, int n)
{
    bench_stats st;
    bench_stats_of(v, n, &st);
    return st.median;
}

// The bake of prt.accuracy: one warm-up bake, then `reps` timed ones (their median in *bake_ms); *d keeps the last.
static bn_result accuracy_bake(bench *b, const scene *s, const prt_settings *st, int reps, prt_data *d, double *bake_ms)
{
    double ms[3];
    *bake_ms = NAN;
    for (int i = 0; i <= reps; i++) {
        prt_bake_stats stats = {0};
        if (i) prt_data_free(d);
        if (prt_bake_scene(b->ctx, s, st, &(prt_bake_desc){.quiet = true}, d, &stats)) return BN_EFAIL;
        if (i) ms[i - 1] = 1e3 * stats.total_s;
    }
    *bake_ms = median_of(ms, reps);
    return BN_OK;
}

// The path tracer's points: after one warm-up image, `reps` images per sample count (each its own seed), their
// median time (the samples' dispatches only: the tracer's creation and the read-back excluded) and median error.
static void accuracy_path(bench *b, const scene *s, const image *env_img, const render_camera *cam, const accuracy_ref *ref, int reps)
{
    static const uint32_t spps[] = {1, 4, 16, 64};
    image img;
    double ms;
    if (!path_image(b, s, env_img, cam, 1, 99, &img, NULL, &ms)) image_free(&img); // warm-up
    for (int i = 0; i < (b->smoke ? 2 : 4); i++) {
        double t[3], e[3], sig[3];
        int n = 0;
        for (int r = 0; r < reps; r++) {
            float *var = NULL;
            if (path_image(b, s, env_img, cam, spps[i], 2 + 16 * (uint64_t)i + (uint64_t)r, &img, spps[i] > 1 ? &var : NULL, &t[n])) break;
            accuracy_err err = bench_fault("prt.accuracy") ? (accuracy_err){NAN, NAN} : accuracy_error(&img, ref);
            e[n] = err.e, sig[n] = err.sigma, n++;
            image_free(&img);
            free(var);
        }
        char point[16];
        snprintf(point, sizeof point, "%u spp", spps[i]);
        accuracy_err med = {n == reps ? median_of(e, n) : NAN, n == reps ? median_of(sig, n) : NAN};
        accuracy_point(b, "path", 0, spps[i], n == reps ? median_of(t, n) : NAN, n,
                       "the dispatches of all its samples (tracer creation and read-back excluded); error: the median over the runs",
                       med, n < reps ? "a path-traced image failed" : NULL, "path tracer: all its samples", point);
    }
}

static void accuracy(bench *b, const scene *s)
{
    image env_img = {0};
    accuracy_ref ref = {0};
    prt_data d = {0};
    const char *label = "prt-object (sun-less sky)";
    if (envmap_open("sky:sun=0", b->smoke ? 128 : 512, &env_img)) return;
    render_camera cam;
    camera_from_scene(s, -1, b->width, b->height, &cam);
    double ms;
    // The reference's noise must stay below the errors it measures: at 8 spp (the smoke run's size before) it
    // hid order 3's 2-3 % (the noise-removed error came out 0); 32 spp resolves it at 160 x 90.
    uint32_t ref_spp = b->smoke ? 32 : 256;
    if (path_image(b, s, &env_img, &cam, ref_spp, 1, &ref.mean, &ref.var, &ms)) goto out;
    ref.mask = calloc((size_t)b->width * b->height, 1);
    rt_bvh bvh;
    if (rt_bvh_init_scene(&bvh, s, NULL)) goto out;
    for (uint32_t y = 0; y < b->height; y++)
        for (uint32_t x = 0; x < b->width; x++) {
            vec3 o, dir;
            rt_hit h;
            camera_pixel_ray(&cam, x + 0.5f, y + 0.5f, &o, &dir);
            ref.mask[(size_t)y * b->width + x] = rt_closest_hit(&bvh, o, dir, 0, INFINITY, &h);
        }
    rt_bvh_finish(&bvh);
    printf("  accuracy prt-object   reference: path tracer, --bounces 0, %u spp, %ux%u (%.1f s)\n", ref_spp, b->width, b->height, 1e-3 * ms);
    // PRT: one bake at the highest order serves every order (its first coefficients); its time is a point of its own.
    prt_settings st;
    prt_settings_default(&st, PRT_SHADOWED);
    st.order = b->smoke ? 3 : 8, st.rays = b->smoke ? 64 : 1024;
    int reps = b->smoke ? 2 : 3;
    double bake_ms;
    if (accuracy_bake(b, s, &st, reps, &d, &bake_ms)) {
        accuracy_point(b, "prt", st.order, 0, NAN, 0, "the bake", (accuracy_err){NAN, NAN}, "the bake failed", "", "");
        goto out;
    }
    image img;
    double raster_ms = raster_frames(b, s, &env_img, label, &img);
    accuracy_point(b, "raster", 3, 0, raster_ms, b->frames, "one frame: shadow maps, G-buffer and lighting (median of the frames)",
                   img.px ? accuracy_error(&img, &ref) : (accuracy_err){NAN, NAN}, img.px ? NULL : "the raster frame failed",
                   "raster: unshadowed SH irradiance, frame", "L=3");
    image_free(&img);
    static const int orders[] = {1, 2, 3, 4, 5, 6, 8};
    int norders = b->smoke ? 2 : 7;
    for (int sh = 0; sh < 2; sh++)
        for (int i = 0; i < norders; i++) {
            int order = b->smoke ? 1 + 2 * i : orders[i];
            ms = prt_frames(b, s, &env_img, &d, label, (prt_shading)sh, order, raster_ms, &img);
            char point[16];
            snprintf(point, sizeof point, "L=%d", order);
            accuracy_err err = img.px ? accuracy_error(&img, &ref) : (accuracy_err){NAN, NAN};
            accuracy_point(b, "prt", order, 0, ms, b->frames, "one frame (median of the frames); the bake excluded: its own point",
                           err, img.px ? NULL : "the PRT frame failed", sh ? "PRT shadowed, per pixel: frame" : "PRT shadowed, per vertex: frame",
                           point);
            // The bake and the first frame together: what the first image costs when nothing is cached.
            if (!sh && order == st.order) {
                char what[160];
                snprintf(what, sizeof what, "the bake (order %d, %u rays per vertex; median of %d after a warm-up) plus one frame's median",
                         st.order, st.rays, reps);
                accuracy_point(b, "prt.bake+frame", order, 0, bake_ms + ms, reps, what, err, img.px ? NULL : "the PRT frame failed",
                               "PRT per vertex: bake + first frame", point);
            }
            image_free(&img);
        }
    // The path tracer itself: its error is its noise, falling as 1/sqrt(spp).
    accuracy_path(b, s, &env_img, &cam, &ref, reps);
out:
    prt_data_free(&d);
    image_free(&ref.mean);
    free(ref.var);
    free(ref.mask);
    image_free(&env_img);
}

void bench_suite_prt(bench *b)
{
    image env_img = {0};
    if (envmap_open("sky", b->smoke ? 128 : 512, &env_img)) return;
    // Bake time against vertex count: knots of 1k .. 1M vertices; rays per vertex down to keep each bake < ~1 min.
    static const uint32_t knots[][3] = {{64, 16, 1024}, {256, 16, 1024}, {512, 32, 1024}, {1024, 64, 128}, {2048, 128, 32}, {4096, 256, 8}};
    int nk = b->smoke ? 1 : 6;
    for (int i = 0; i < nk; i++) {
        scene s;
        knot_scene(knots[i][0], knots[i][1], &s);
        char label[64];
        snprintf(label, sizeof label, "knot-%uk", (s.vertex_count + 500) / 1000);
        bake_one(b, label, &s, PRT_SHADOWED, 5, b->smoke ? 32 : knots[i][2], -1, PRT_BAKE_GPU);
        scene_free(&s);
    }
    // Against order, rays and transport on prt-object.
    scene po;
    if (scene_builtin("prt-object", &po) == BN_OK) {
        if (!b->smoke) {
            int orders[] = {1, 3, 5, 8};
            for (int i = 0; i < 4; i++) bake_one(b, "prt-object", &po, PRT_SHADOWED, orders[i], 1024, -1, PRT_BAKE_GPU);
            uint32_t rays[] = {64, 256, 4096};
            for (int i = 0; i < 3; i++) bake_one(b, "prt-object", &po, PRT_SHADOWED, 5, rays[i], -1, PRT_BAKE_GPU);
            bake_one(b, "prt-object", &po, PRT_UNSHADOWED, 5, 1024, -1, PRT_BAKE_GPU);
            bake_one(b, "prt-object", &po, PRT_INTERREFLECTED, 5, 1024, 2, PRT_BAKE_GPU);
            bake_one(b, "prt-object", &po, PRT_GLOSSY, 3, 1024, 0, PRT_BAKE_GPU);
        }
        // Frames against order, per vertex and per pixel, next to raster.
        prt_settings st;
        prt_settings_default(&st, PRT_SHADOWED);
        st.order = b->smoke ? 3 : 8, st.rays = b->smoke ? 16 : 256, st.max_edge_m = 0;
        prt_data d;
        if (prt_bake_scene(b->ctx, &po, &st, &(prt_bake_desc){.quiet = true}, &d, NULL) == BN_OK) {
            double raster_ms = raster_frames(b, &po, &env_img, "prt-object", NULL);
            int orders[] = {1, 2, 3, 4, 5, 6, 8};
            int no = b->smoke ? 1 : 7;
            for (int i = 0; i < no; i++)
                for (int sh = 0; sh < 2; sh++)
                    prt_frames(b, &po, &env_img, &d, "prt-object", (prt_shading)sh, b->smoke ? 3 : orders[i], raster_ms, NULL);
            prt_data_truncate(&d, b->smoke ? 3 : 5);
            cache_sizes(b, &po, "prt-object", &d);
            prt_data_free(&d);
        }
        accuracy(b, &po);
        scene_free(&po);
    }
    // The shared Suzanne (11,808 vertices): issue 5's bake target, and its frame cost next to raster.
    const char *suz = bench_shared(b, "gltf/Suzanne/glTF/Suzanne.gltf");
    scene s;
    if (suz && !b->smoke && scene_load(suz, &(scene_load_opts){0}, &s) == BN_OK) {
        bake_one(b, "Suzanne", &s, PRT_SHADOWED, 5, 1024, -1, PRT_BAKE_GPU);
        prt_settings st;
        prt_settings_default(&st, PRT_SHADOWED);
        st.order = 5, st.rays = 64, st.max_edge_m = 0;
        prt_data d;
        if (prt_bake_scene(b->ctx, &s, &st, &(prt_bake_desc){.quiet = true}, &d, NULL) == BN_OK) {
            double raster_ms = raster_frames(b, &s, &env_img, "Suzanne", NULL);
            for (int sh = 0; sh < 2; sh++) prt_frames(b, &s, &env_img, &d, "Suzanne", (prt_shading)sh, 5, raster_ms, NULL);
            cache_sizes(b, &s, "Suzanne", &d);
            prt_data_free(&d);
        }
        scene_free(&s);
    }
    // The CPU path (the threaded C twin, every core; auto's choice where the Vulkan device is a CPU) on the bakes
    // above, next to their GPU rows (issue 15): the Suzanne target and prt-object's transports.
    if (suz && !b->smoke && scene_load(suz, &(scene_load_opts){0}, &s) == BN_OK) {
        bake_one(b, "Suzanne", &s, PRT_SHADOWED, 5, 1024, -1, PRT_BAKE_CPU);
        scene_free(&s);
    }
    if (scene_builtin("prt-object", &po) == BN_OK) {
        bake_one(b, "prt-object", &po, PRT_SHADOWED, 5, b->smoke ? 32 : 1024, -1, PRT_BAKE_CPU);
        if (!b->smoke) {
            bake_one(b, "prt-object", &po, PRT_UNSHADOWED, 5, 1024, -1, PRT_BAKE_CPU);
            bake_one(b, "prt-object", &po, PRT_INTERREFLECTED, 5, 1024, 2, PRT_BAKE_CPU);
            bake_one(b, "prt-object", &po, PRT_GLOSSY, 3, 1024, 0, PRT_BAKE_CPU);
        }
        scene_free(&po);
    }
    image_free(&env_img);
}
