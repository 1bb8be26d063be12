// Suite "sh": GPU SH projection (passes/sh_project.h) in texels x coefficients per second against map size and order,
// lat-long maps (W = 4N, H = 2N: the lat-long that envmap_open makes of an N-texel cube) and cube maps (6 N^2), with
// the CPU float 2-thread projection sh_project_latlong_f of the same lat-long map as the baseline in the same run.
// GPU: wall time per submit (submit to fence) and timestamps (projection + reduction); CPU: wall time per call.
// The map is the analytic sky (envmap_sky_generate); cubes come from it by the GPU conversion, which is timed too.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "core/util.h"
#include "harness.h"
#include "image/envmap.h"
#include "passes/cube_convert.h"
#include "passes/sh_project.h"

// Iterations of one measurement: the harness's count, fewer (at least 5) when one iteration takes over 0.2 s, so
// the large configurations keep the suite to minutes.
static int iterations(const bench *b, double first_s)
{
    int n = b->frames;
    if (first_s > 0.2) n = (int)fmin(n, fmax(5.0, 4.0 / first_s));
    return n;
}

static double throughput_g(uint64_t texels, int order, double ms) { return (double)texels * order * order / (ms * 1e6); }

// GPU projection of `img`: warm-up (the first dispatch of a pipeline includes lavapipe's JIT), then timed submits.
static double measure_gpu(bench *b, sh_gpu_projector *p, sh_gpu_source src, const gpu_image *img, int order,
                          const char *precision, uint32_t n_face_or_w, uint32_t h)
{
    gpu_context *ctx = b->ctx;
    sh_gpu_projection j;
    if (sh_gpu_projection_create(ctx, p, src, order, img->width, img->height, &j)) return NAN;
    const uint64_t texels = src == SH_GPU_CUBE ? 6ull * img->width * img->width : (uint64_t)img->width * img->height;
    int total = b->warmup + b->frames, n = 0;
    bool failed = false;
    double *wall = calloc((size_t)total, sizeof *wall), *gpu = calloc((size_t)total, sizeof *gpu);
    char what[160];
    snprintf(what, sizeof what, "sh %s %s %ux%u order %d", src == SH_GPU_CUBE ? "cube" : "lat-long", precision, n_face_or_w, h, order);
    progress pr;
    progress_begin(&pr, what, (uint64_t)total);
    for (int f = 0; f < total; f++) {
        VkCommandBuffer cmd = gpu_cmd_begin(ctx, "bench.sh");
        gpu_timer_frame_begin(ctx, &p->timer, cmd);
        sh_gpu_projection_record(ctx, cmd, p, &j, img);
        double ms;
        if (gpu_cmd_submit_wait(ctx, cmd, &ms)) {
            failed = true;
            break;
        }
        gpu_timer_collect(ctx, &p->timer);
        progress_update(&pr, (uint64_t)f + 1);
        if (f == b->warmup) total = b->warmup + iterations(b, ms * 1e-3);
        if (f < b->warmup) continue;
        wall[n] = ms;
        gpu[n] = gpu_timer_ms(&p->timer, SH_GPU_PROJECT) + gpu_timer_ms(&p->timer, SH_GPU_REDUCE);
        n++;
    }
    progress_end(&pr);
    bench_stats st;
    bench_stats_of(wall, n, &st);
    bench_begin(b, "sh.project_gpu");
    bench_param_str(b, "source", src == SH_GPU_CUBE ? "cube" : "latlong");
    bench_param_str(b, "precision", precision);
    bench_param_num(b, src == SH_GPU_CUBE ? "face" : "width", n_face_or_w);
    bench_param_num(b, "height", h);
    bench_param_num(b, "texels", (double)texels);
    bench_param_num(b, "order", order);
    if (failed) bench_failed(b, "a projection failed"), n = 0, bench_stats_of(wall, 0, &st);
    bench_stats_write(b, "wall_ms", &st);
    bench_samples(b, "gpu_ms", gpu, n);
    bench_param_num(b, "gtexel_coeff_per_s", throughput_g(texels, order, st.median));
    bench_end(b);
    free(wall);
    free(gpu);
    sh_gpu_projection_destroy(ctx, &j);
    return st.median;
}

static double measure_cpu(bench *b, const image *img, int order)
{
    int total = b->warmup + b->frames, n = 0;
    bool failed = false;
    double *wall = calloc((size_t)total, sizeof *wall);
    char what[160];
    snprintf(what, sizeof what, "sh cpu float 2 threads %ux%u order %d", img->width, img->height, order);
    progress pr;
    progress_begin(&pr, what, (uint64_t)total);
    for (int f = 0; f < total; f++) {
        sh_coeffs c;
        double t0 = time_now_s();
        if (sh_project_latlong_f(order, img, 2, "bench map", &c)) {
            failed = true;
            break;
        }
        double ms = 1e3 * (time_now_s() - t0);
        progress_update(&pr, (uint64_t)f + 1);
        if (f == b->warmup) total = b->warmup + iterations(b, ms * 1e-3);
        if (f < b->warmup) continue;
        wall[n++] = ms;
    }
    progress_end(&pr);
    bench_stats st;
    bench_stats_of(wall, n, &st);
    bench_begin(b, "sh.project_cpu_float_2threads");
    bench_param_num(b, "width", img->width);
    bench_param_num(b, "height", img->height);
    bench_param_num(b, "texels", (double)img->width * img->height);
    bench_param_num(b, "order", order);
    if (failed) bench_failed(b, "a projection failed"), n = 0, bench_stats_of(wall, 0, &st);
    bench_stats_write(b, "wall_ms", &st);
    bench_param_num(b, "gtexel_coeff_per_s", throughput_g((uint64_t)img->width * img->height, order, st.median));
    bench_end(b);
    free(wall);
    return st.median;
}

static void measure_size(bench *b, sh_gpu_projector *pd, sh_gpu_projector *pf, cube_converter *cc, uint32_t n,
                         const int *orders, int norders)
{
    gpu_context *ctx = b->ctx;
    const uint32_t w = 4 * n, h = 2 * n;
    image img;
    if (envmap_sky_generate(&envmap_sky_default, w, &img)) return;
    gpu_image ll = {0}, cube = {0};
    if (sh_gpu_upload_latlong(ctx, &img, "bench.latlong", &ll) || cube_convert_image_create(ctx, n, "bench.cube", &cube)) goto out;
    double conv_ms = 0;
    if (cube_convert_run(ctx, cc, &ll, &cube, 0, NULL) || cube_convert_run(ctx, cc, &ll, &cube, 0, &conv_ms)) goto out;
    bench_begin(b, "sh.cube_convert_gpu");
    bench_param_num(b, "face", n);
    bench_param_num(b, "latlong_width", w);
    bench_param_num(b, "samples", cube_convert_samples(h, n));
    bench_param_num(b, "wall_ms", conv_ms);
    bench_end(b);
    const char *main_precision = pd->use_double ? "double" : "float";
    for (int i = 0; i < norders; i++) {
        int order = orders[i];
        double cpu = measure_cpu(b, &img, order);
        double gl = measure_gpu(b, pd, SH_GPU_LATLONG, &ll, order, main_precision, w, h);
        double gc = measure_gpu(b, pd, SH_GPU_CUBE, &cube, order, main_precision, n, n);
        double glf = NAN, gcf = NAN;
        if (pf && order == SH_MAX_ORDER) {
            glf = measure_gpu(b, pf, SH_GPU_LATLONG, &ll, order, "float", w, h);
            gcf = measure_gpu(b, pf, SH_GPU_CUBE, &cube, order, "float", n, n);
        }
        uint64_t tl = (uint64_t)w * h, tc = 6ull * n * n;
        printf("  L=%2d lat-long %4ux%-4u: CPU float x2 %8.2f ms (%5.2f G/s)  GPU %s %8.2f ms (%5.2f G/s, %.2fx CPU)", order, w, h,
               cpu, throughput_g(tl, order, cpu), main_precision, gl, throughput_g(tl, order, gl), cpu / gl);
        if (pf && order == SH_MAX_ORDER) printf("  float %8.2f ms (%5.2f G/s)", glf, throughput_g(tl, order, glf));
        printf("\n  L=%2d cube 6x%4u^2     : GPU %s %8.2f ms (%5.2f G/s)", order, n, main_precision, gc, throughput_g(tc, order, gc));
        if (pf && order == SH_MAX_ORDER) printf("  float %8.2f ms (%5.2f G/s)", gcf, throughput_g(tc, order, gcf));
        printf("\n");
    }
out:
    gpu_image_destroy(ctx, &cube);
    gpu_image_destroy(ctx, &ll);
    image_free(&img);
}

void bench_suite_sh(bench *b)
{
    sh_gpu_projector pd, pf;
    cube_converter cc;
    if (sh_gpu_projector_create(b->ctx, SH_GPU_AUTO, &pd)) return;
    bool have_float = pd.use_double && sh_gpu_projector_create(b->ctx, SH_GPU_FLOAT, &pf) == BN_OK;
    if (cube_convert_create(b->ctx, &cc)) goto out;
    if (b->smoke) {
        const int orders[2] = {3, 10};
        measure_size(b, &pd, have_float ? &pf : NULL, &cc, 64, orders, 2);
    } else {
        const int all[10] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10}, some[3] = {1, 3, 10};
        const uint32_t sizes[5] = {64, 128, 256, 512, 1024};
        for (int s = 0; s < 5; s++)
            measure_size(b, &pd, have_float ? &pf : NULL, &cc, sizes[s], sizes[s] == 256 ? all : some, sizes[s] == 256 ? 10 : 3);
    }
    cube_convert_destroy(b->ctx, &cc);
out:
    if (have_float) sh_gpu_projector_destroy(b->ctx, &pf);
    sh_gpu_projector_destroy(b->ctx, &pd);
}
