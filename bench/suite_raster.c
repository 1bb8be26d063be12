// Suite "raster": the foundation renderer's passes (shadow maps, G-buffer, deferred lighting) per scene and size.
// Every frame re-renders the shadow maps, so the shadow pass is timed too.
#include <stdio.h>
#include <stdlib.h>

#include "core/util.h"
#include "harness.h"
#include "image/envmap.h"
#include "passes/raster.h"

static void measure(bench *b, const scene *s, const char *label, uint32_t w, uint32_t h)
{
    gpu_context *ctx = b->ctx;
    image env_img = {0};
    if (s->environment[0] && envmap_open(s->environment, 512, &env_img)) return;
    gpu_scene gs;
    gpu_environment env;
    raster_renderer rr;
    if (gpu_scene_create(ctx, s, &gs)) goto out_img;
    if (gpu_environment_create(ctx, env_img.px ? &env_img : NULL, 1.0f, &env)) goto out_scene;
    raster_settings rs = {.width = w, .height = h, .shadow_size = b->smoke ? 256 : 1024, .pcf_radius = 1};
    if (raster_create(ctx, &gs, &rs, &rr)) goto out_env;
    render_camera cam;
    camera_from_scene(s, -1, w, h, &cam);
    int total = b->warmup + b->frames;
    double *wall = calloc((size_t)total, sizeof *wall), *gpu[RASTER_SCOPE_COUNT], *gpu_sum = calloc((size_t)total, sizeof(double));
    for (int i = 0; i < RASTER_SCOPE_COUNT; i++) gpu[i] = calloc((size_t)total, sizeof(double));
    progress p;
    char what[160];
    snprintf(what, sizeof what, "raster %s %ux%u", label, w, h);
    progress_begin(&p, what, (uint64_t)total);
    int n = 0;
    for (int f = 0; f < total; f++) {
        VkCommandBuffer cmd = gpu_cmd_begin(ctx, "bench.raster");
        gpu_timer_frame_begin(ctx, &rr.timer, cmd);
        rr.shadows_dirty = true;
        raster_record(ctx, cmd, &rr, &gs, &env, &cam);
        double ms;
        if (gpu_cmd_submit_wait(ctx, cmd, &ms)) break;
        gpu_timer_collect(ctx, &rr.timer);
        progress_update(&p, (uint64_t)f + 1);
        if (f < b->warmup) continue;
        wall[n] = ms;
        gpu_sum[n] = 0;
        for (int i = 0; i < RASTER_SCOPE_COUNT; i++) gpu[i][n] = gpu_timer_ms(&rr.timer, i), gpu_sum[n] += gpu[i][n];
        n++;
    }
    progress_end(&p);
    bench_begin(b, "raster.frame");
    bench_param_str(b, "scene", label);
    bench_param_num(b, "width", w);
    bench_param_num(b, "height", h);
    bench_param_num(b, "triangles", s->index_count / 3);
    bench_param_num(b, "lights", s->light_count);
    bench_param_num(b, "shadow_size", rs.shadow_size);
    if (n < b->frames) bench_failed(b, "a frame's submit failed"), n = 0;
    bench_samples(b, "wall_ms", wall, n);
    bench_samples(b, "gpu_total_ms", gpu_sum, n);
    json_key(b->json, "gpu_ms");
    json_object_begin(b->json);
    for (int i = 0; i < RASTER_SCOPE_COUNT; i++) bench_samples(b, raster_scope_names[i], gpu[i], n);
    json_object_end(b->json);
    bench_end(b);
    bench_stats st;
    bench_stats_of(wall, n, &st);
    printf("  %-16s %5ux%-5u wall median %8.2f ms (p95 %.2f, min %.2f)\n", label, w, h, st.median, st.p95, st.min);
    for (int i = 0; i < RASTER_SCOPE_COUNT; i++) free(gpu[i]);
    free(gpu_sum);
    free(wall);
    raster_destroy(ctx, &rr);
out_env:
    gpu_environment_destroy(ctx, &env);
out_scene:
    gpu_scene_destroy(ctx, &gs);
out_img:
    image_free(&env_img);
}

void bench_suite_raster(bench *b)
{
    const char *builtins[] = {"cornell", "cornell-open", "prt-object"};
    uint32_t sizes[2][2] = {{b->width, b->height}, {2 * b->width, 2 * b->height}};
    int nsizes = b->smoke ? 1 : 2;
    for (int i = 0; i < 3; i++) {
        scene s;
        if (scene_builtin(builtins[i], &s)) continue;
        for (int k = 0; k < nsizes; k++) measure(b, &s, builtins[i], sizes[k][0], sizes[k][1]);
        scene_free(&s);
    }
    const char *suz = bench_shared(b, "gltf/Suzanne/glTF/Suzanne.gltf");
    scene s;
    if (suz && !b->smoke && scene_load(suz, &(scene_load_opts){0}, &s) == BN_OK) {
        for (int k = 0; k < nsizes; k++) measure(b, &s, "Suzanne", sizes[k][0], sizes[k][1]);
        scene_free(&s);
    }
}
