// Suite "prt_haar": the whole Haar relighting frame (passes/prt_haar_render.h, docs/wavelets.md) on prt-object under
// the sky with a sun, next to the SH order-8 per-vertex frame of the same scene, bake mesh and size (issue 10's speed
// target: the Haar frame at K = 1 % within 2x the SH order-8 frame).
//   prt_haar.frame   warm-up, then N frames: medians of wall time per submit and of every GPU scope (haar.resample,
//                    haar.transform, haar.select, prt.shade, prt.draw), for K = 0.1 %, 1 % and 10 % of 6 R^2 (area
//                    rule) by both walks of the product (the row's entries, the kept terms), and the three rules at
//                    1 % (the automatic walk). Parameter "lighting": "reused" = the map and its rotation unchanged,
//                    so after the first frame prt_haar_record reuses the lighting buffers (sparse products + draw
//                    only; the haar.* samples of such frames are null); "rotating" = the map turns 1 degree of yaw
//                    per frame, so every frame also resamples, transforms and selects (K = 1 %, each rule)
//   prt_haar.sh8     the SH frame it is compared with (order 8, shadowed, per-vertex shading)
// Timings are reported, never asserted.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "harness.h"
#include "image/envmap.h"
#include "passes/prt_bake.h"
#include "passes/prt_haar_bake.h"
#include "passes/prt_haar_render.h"
#include "sh/sh.h"

typedef struct frame_bed {
    gpu_scene gs;
    gpu_environment env;
    render_camera cam;
} frame_bed;

static void failed_row(bench *b, const char *name, const char *why)
{
    bench_begin(b, name);
    bench_failed(b, why);
    bench_end(b);
}

// Median wall ms of the Haar frame with (rule, k); the row prt_haar.frame.
static double haar_frames(bench *b, frame_bed *fb, const prt_haar_data *d, basis_select_rule rule, uint32_t k, prt_haar_walk walk,
                          bool rotating, double sh_ms)
{
    prt_haar_renderer r;
    prt_haar_render_settings s = {.base = {.width = b->width, .height = b->height, .timer_slots = 1}, .terms = k, .rule = rule,
                                  .walk = walk};
    if (prt_haar_renderer_create(b->ctx, d, &s, &r)) {
        failed_row(b, "prt_haar.frame", "the renderer could not be made");
        return NAN;
    }
    enum { SCOPES = HAAR_GPU_SCOPE_COUNT + PRT_SCOPE_COUNT };
    const int total = b->warmup + b->frames;
    double *wall = calloc((size_t)total, sizeof *wall), *gpu[SCOPES];
    for (int i = 0; i < SCOPES; i++) gpu[i] = calloc((size_t)total, sizeof(double));
    int n = 0;
    for (int f = 0; f < total; f++) {
        double rot[3][3];
        sh_rotation_matrix_euler_deg(rotating ? f + 1.0 : 0.0, 0, 0, rot);
        gpu_environment_rotate(&fb->env, rot);
        const uint64_t runs = r.lighting_runs;
        VkCommandBuffer cmd = gpu_cmd_begin(b->ctx, "bench.prt_haar");
        gpu_timer_frame_begin(b->ctx, &r.light_pass.timer, cmd);
        gpu_timer_frame_begin(b->ctx, &r.base.timer, cmd);
        prt_haar_record(b->ctx, cmd, &r, &fb->gs, &fb->env, &fb->cam, NULL);
        double ms;
        if (gpu_cmd_submit_wait(b->ctx, cmd, &ms)) break;
        gpu_timer_collect(b->ctx, &r.light_pass.timer);
        gpu_timer_collect(b->ctx, &r.base.timer);
        if (f < b->warmup) continue;
        wall[n] = ms;
        // gpu_timer keeps the last times of scopes a frame did not record: a reused frame's are null.
        for (int i = 0; i < HAAR_GPU_SCOPE_COUNT; i++) gpu[i][n] = r.lighting_runs > runs ? gpu_timer_ms(&r.light_pass.timer, i) : NAN;
        for (int i = 0; i < PRT_SCOPE_COUNT; i++) gpu[HAAR_GPU_SCOPE_COUNT + i][n] = gpu_timer_ms(&r.base.timer, i);
        n++;
    }
    if (n < b->frames) n = 0; // a failed submit: the row says so, its times null
    double *copy = calloc((size_t)(n ? n : 1), sizeof *copy);
    memcpy(copy, wall, (size_t)n * sizeof *copy);
    bench_stats st;
    bench_stats_of(copy, n, &st);
    free(copy);
    bench_begin(b, "prt_haar.frame");
    bench_param_str(b, "scene", "prt-object");
    bench_param_str(b, "rule", basis_select_name(rule));
    bench_param_str(b, "lighting", rotating ? "rotating" : "reused");
    bench_param_num(b, "terms", k);
    bench_param_str(b, "walk", prt_haar_walk_for(&r) == PRT_HAAR_WALK_KEPT ? "kept" : "rows");
    bench_param_num(b, "cube_size", d->settings.cube_size);
    bench_param_num(b, "coefficients", d->coeff_count);
    bench_param_num(b, "vertices", d->mesh.vertex_count);
    bench_param_num(b, "entries_per_vertex", d->mesh.vertex_count ? (double)d->entry_count / d->mesh.vertex_count : 0);
    bench_param_num(b, "width", b->width);
    bench_param_num(b, "height", b->height);
    if (!n) bench_failed(b, "a frame's submit failed");
    bench_param_num(b, "sh8_wall_median_ms", sh_ms);
    bench_param_num(b, "ratio_to_sh8", st.median / sh_ms);
    bench_samples(b, "wall_ms", wall, n);
    json_key(b->json, "gpu_ms");
    json_object_begin(b->json);
    for (int i = 0; i < HAAR_GPU_SCOPE_COUNT; i++) bench_samples(b, haar_gpu_scope_names[i], gpu[i], n);
    for (int i = 0; i < PRT_SCOPE_COUNT; i++) bench_samples(b, prt_scope_names[i], gpu[HAAR_GPU_SCOPE_COUNT + i], n);
    json_object_end(b->json);
    bench_end(b);
    printf("  frame prt-object haar R %u K %5u %-9s %-4s %-8s %5ux%-4u wall median %8.3f ms (%.2fx SH order 8)\n", d->settings.cube_size,
           k, basis_select_name(rule), prt_haar_walk_for(&r) == PRT_HAAR_WALK_KEPT ? "kept" : "rows", rotating ? "rotating" : "reused",
           b->width, b->height, st.median, st.median / sh_ms);
    const double id[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    gpu_environment_rotate(&fb->env, id);
    for (int i = 0; i < SCOPES; i++) free(gpu[i]);
    free(wall);
    prt_haar_renderer_destroy(b->ctx, &r);
    return st.median;
}

// Median wall ms of the SH per-vertex frame of d at its order; the row prt_haar.sh8.
static double sh_frames(bench *b, frame_bed *fb, const prt_data *d)
{
    sh_coeffs map, light;
    prt_renderer r;
    const int order = d->settings.order;
    double id[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    if (prt_lighting_project(b->ctx, &fb->env, order, &map) ||
        prt_renderer_create(b->ctx, d, &(prt_render_settings){.width = b->width, .height = b->height, .order = order, .timer_slots = 1}, &r)) {
        failed_row(b, "prt_haar.sh8", "the SH renderer could not be made");
        return NAN;
    }
    prt_lighting_prepare(&map, id, NULL, &light);
    prt_renderer_set_lighting(&r, &light);
    const int total = b->warmup + b->frames;
    double *wall = calloc((size_t)total, sizeof *wall);
    int n = 0;
    for (int f = 0; f < total; f++) {
        VkCommandBuffer cmd = gpu_cmd_begin(b->ctx, "bench.prt_haar.sh");
        gpu_timer_frame_begin(b->ctx, &r.timer, cmd);
        prt_record(b->ctx, cmd, &r, &fb->gs, &fb->env, &fb->cam);
        double ms;
        if (gpu_cmd_submit_wait(b->ctx, cmd, &ms)) break;
        gpu_timer_collect(b->ctx, &r.timer);
        if (f >= b->warmup) wall[n++] = ms;
    }
    if (n < b->frames) n = 0;
    double *copy = calloc((size_t)(n ? n : 1), sizeof *copy);
    memcpy(copy, wall, (size_t)n * sizeof *copy);
    bench_stats st;
    bench_stats_of(copy, n, &st);
    free(copy);
    bench_begin(b, "prt_haar.sh8");
    bench_param_str(b, "scene", "prt-object");
    bench_param_num(b, "order", order);
    bench_param_num(b, "vertices", d->mesh.vertex_count);
    bench_param_num(b, "width", b->width);
    bench_param_num(b, "height", b->height);
    if (!n) bench_failed(b, "a frame's submit failed");
    bench_samples(b, "wall_ms", wall, n);
    bench_end(b);
    printf("  frame prt-object SH order %d %5ux%-4u wall median %8.3f ms\n", order, b->width, b->height, st.median);
    free(wall);
    prt_renderer_destroy(b->ctx, &r);
    return st.median;
}

void bench_suite_prt_haar(bench *b)
{
    image env_img = {0};
    scene po;
    if (envmap_open("sky", b->smoke ? 128 : 1024, &env_img)) return;
    if (scene_builtin("prt-object", &po) != BN_OK) {
        image_free(&env_img);
        return;
    }
    frame_bed fb;
    camera_from_scene(&po, -1, b->width, b->height, &fb.cam);
    bool have_gs = gpu_scene_create(b->ctx, &po, &fb.gs) == BN_OK;
    bool have_env = have_gs && gpu_environment_create(b->ctx, &env_img, 1.0f, &fb.env) == BN_OK;
    // The same bake mesh for both bases: the default subdivision (auto edge), or none in the smoke run.
    prt_settings st;
    prt_settings_default(&st, PRT_SHADOWED);
    st.order = b->smoke ? 3 : 8, st.rays = b->smoke ? 16 : 1024, st.max_edge_m = b->smoke ? 0 : -1;
    prt_haar_settings hs;
    prt_haar_settings_default(&hs, PRT_SHADOWED);
    hs.cube_size = b->smoke ? 8 : 32, hs.max_edge_m = st.max_edge_m;
    prt_data d = {0};
    prt_haar_data hd = {0};
    if (!have_env || prt_bake_scene(b->ctx, &po, &st, &(prt_bake_desc){.quiet = true}, &d, NULL) ||
        prt_haar_bake_scene(b->ctx, &po, &hs, &(prt_haar_bake_desc){.quiet = true}, &hd, NULL)) {
        failed_row(b, "prt_haar.frame", "the scene, map or a bake could not be made");
    } else {
        const double sh_ms = sh_frames(b, &fb, &d);
        const uint32_t n = hd.coeff_count, ks[3] = {(uint32_t)fmax(6, lround(n * 0.001)), prt_haar_default_terms(hs.cube_size),
                                                    (uint32_t)lround(n * 0.1)};
        for (int i = 0; i < 3; i++)
            for (int w = PRT_HAAR_WALK_ROWS; w <= PRT_HAAR_WALK_KEPT; w++)
                haar_frames(b, &fb, &hd, BASIS_SELECT_AREA, ks[i], w, false, sh_ms);
        haar_frames(b, &fb, &hd, BASIS_SELECT_AREA, ks[1], PRT_HAAR_WALK_AUTO, true, sh_ms);
        if (!b->smoke) {
            for (int rot = 0; rot < 2; rot++) {
                haar_frames(b, &fb, &hd, BASIS_SELECT_MAGNITUDE, ks[1], PRT_HAAR_WALK_AUTO, rot, sh_ms);
                haar_frames(b, &fb, &hd, BASIS_SELECT_TRANSPORT, ks[1], PRT_HAAR_WALK_AUTO, rot, sh_ms);
            }
        }
    }
    prt_haar_data_free(&hd);
    prt_data_free(&d);
    if (have_env) gpu_environment_destroy(b->ctx, &fb.env);
    if (have_gs) gpu_scene_destroy(b->ctx, &fb.gs);
    scene_free(&po);
    image_free(&env_img);
}
