// Suite "haar": the GPU Haar lighting pass (passes/haar_light.h) against the cube size R: lat-long -> cube
// resampling, the per-face transform and the K-term selection (K = 1 % of the 6 R^2 coefficients, at least the six
// face averages) by each rule, per submit (wall) and by timestamps; the transform against the tile size T (what
// HAAR_GPU_DEFAULT_TILE is chosen from); the C double twin (basis_project + basis_select, one thread) in the same
// run as the baseline. The map is the analytic sky with its sun (envmap_sky_default) at 1024 x 512.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "basis/basis.h"
#include "core/util.h"
#include "harness.h"
#include "image/envmap.h"
#include "passes/haar_light.h"
#include "passes/sh_project.h"
#include "shared.h"

// Iterations: the harness's count, fewer (at least 5) when one takes over 0.2 s (as suite sh does).
static int iterations(const bench *b, double first_s)
{
    int n = b->frames;
    if (first_s > 0.2) n = (int)fmin(n, fmax(5.0, 4.0 / first_s));
    return n;
}

static uint32_t terms_of(uint32_t coeffs) { return coeffs / 100 > 6 ? coeffs / 100 : 6; }

// Median wall ms per submit of transform + select of l->cube (ll NULL) or of resample + transform + select (ll the
// lat-long map), with the timestamp scopes recorded (on lavapipe quote the wall time: docs/benchmarks.md).
static double measure_gpu(bench *b, haar_light_pass *p, haar_lighting *l, const gpu_image *ll, basis_select_rule rule)
{
    const uint32_t k = terms_of(l->coeff_count);
    int total = b->warmup + b->frames, n = 0;
    double *s[4];
    for (int i = 0; i < 4; i++) s[i] = calloc((size_t)total, sizeof(double));
    char what[128];
    snprintf(what, sizeof what, "haar R %u tile %u %s K %u%s", l->cube_size, l->tile, basis_select_name(rule), k,
             ll ? " with resampling" : "");
    progress pr;
    progress_begin(&pr, what, (uint64_t)total);
    for (int f = 0; f < total; f++) {
        haar_light_timing t;
        if (haar_light_run(b->ctx, p, l, ll, ll ? NULL : &l->cube, rule, k, "bench", &t)) break;
        progress_update(&pr, (uint64_t)f + 1);
        if (f == b->warmup) total = b->warmup + iterations(b, t.wall_ms * 1e-3);
        if (f < b->warmup) continue;
        s[0][n] = t.wall_ms, s[1][n] = t.resample_ms, s[2][n] = t.transform_ms, s[3][n] = t.select_ms;
        n++;
    }
    progress_end(&pr);
    bench_stats wall;
    bench_stats_of(s[0], n, &wall);
    bench_begin(b, "haar.light_gpu");
    bench_param_num(b, "cube_size", l->cube_size);
    bench_param_num(b, "tile", l->tile);
    bench_param_num(b, "coeffs", l->coeff_count);
    bench_param_num(b, "terms", k);
    bench_param_str(b, "select", basis_select_name(rule));
    bench_param_str(b, "input", ll ? "latlong 1024x512 (resampled)" : "cube");
    bench_stats_write(b, "wall_ms", &wall);
    if (ll) bench_samples(b, "resample_ms", s[1], n);
    bench_samples(b, "transform_ms", s[2], n);
    bench_samples(b, "select_ms", s[3], n);
    bench_end(b);
    bench_stats tr, se;
    bench_stats_of(s[2], n, &tr), bench_stats_of(s[3], n, &se);
    printf("  R %3u tile %2u %-9s K %4u%s: %8.3f ms per submit (timestamps: transform %7.3f ms, select %7.3f ms)\n",
           l->cube_size, l->tile, basis_select_name(rule), k, ll ? " + resampling" : "", wall.median, tr.median, se.median);
    for (int i = 0; i < 4; i++) free(s[i]);
    return wall.median;
}

// The C twin on the same cube (read back from the GPU conversion): transform + selection in double.
static void measure_cpu(bench *b, haar_lighting *l, const double *weights)
{
    cubemap c;
    if (cube_convert_readback(b->ctx, &l->cube, &c)) return;
    const uint32_t n = l->coeff_count, k = terms_of(n);
    double *field = calloc(3 * (size_t)n, sizeof *field), *coeffs = calloc(3 * (size_t)n, sizeof *coeffs);
    int total = b->warmup + b->frames, m = 0;
    double *wall = calloc((size_t)total, sizeof *wall);
    if (!field || !coeffs || !wall || basis_field_from_cubemap(&l->basis, &c, "bench cube", field)) goto out;
    for (int f = 0; f < total; f++) {
        double t0 = time_now_s();
        basis_project(&l->basis, BASIS_LIGHT, field, 3, coeffs);
        if (basis_select(&l->basis, BASIS_SELECT_TRANSPORT, k, weights, coeffs, 3, NULL, "bench")) break;
        double ms = 1e3 * (time_now_s() - t0);
        if (f == b->warmup) total = b->warmup + iterations(b, ms * 1e-3);
        if (f < b->warmup) continue;
        wall[m++] = ms;
    }
    bench_stats st;
    bench_stats_of(wall, m, &st);
    bench_begin(b, "haar.light_cpu_double");
    bench_param_num(b, "cube_size", l->cube_size);
    bench_param_num(b, "terms", k);
    bench_param_str(b, "select", "transport");
    bench_stats_write(b, "wall_ms", &st);
    bench_end(b);
    printf("  R %3u C double twin (transform + transport select, 1 thread): %8.3f ms\n", l->cube_size, st.median);
out:
    free(field), free(coeffs), free(wall);
    cubemap_free(&c);
}

// The default tile with every rule and the C twin; with `tiles`, the transform at every other tile size too.
static void measure_size(bench *b, haar_light_pass *p, const gpu_image *ll, uint32_t R, bool tiles)
{
    for (uint32_t tile = 0; tile <= (tiles ? HAAR_GPU_MAX_TILE : 0); tile = tile ? tile * 2 : 2) {
        if (tile == HAAR_GPU_DEFAULT_TILE) continue; // measured as tile 0
        haar_lighting l;
        if (haar_lighting_create(b->ctx, &(haar_lighting_desc){.name = "bench.haar", .cube_size = R, .tile = tile}, &l)) return;
        // Fills l.cube from the map, what the measurements without resampling transform.
        if (haar_light_run(b->ctx, p, &l, ll, NULL, BASIS_SELECT_MAGNITUDE, 6, "bench", NULL) == BN_OK) {
            if (tile != 0) {
                measure_gpu(b, p, &l, NULL, BASIS_SELECT_MAGNITUDE);
            } else if (haar_lighting_set_weights(b->ctx, &l, l.basis.support_sr, "bench weights") == BN_OK) {
                // Timing does not depend on the weights' values: the supports' solid angles stand in for a transport summary.
                for (int rule = BASIS_SELECT_MAGNITUDE; rule <= BASIS_SELECT_TRANSPORT; rule++)
                    measure_gpu(b, p, &l, NULL, (basis_select_rule)rule);
                measure_gpu(b, p, &l, ll, BASIS_SELECT_MAGNITUDE);
                measure_cpu(b, &l, l.basis.support_sr);
            }
        }
        haar_lighting_destroy(b->ctx, &l);
    }
}

void bench_suite_haar(bench *b)
{
    haar_light_pass p;
    if (haar_light_pass_create(b->ctx, 1, &p)) return;
    image img;
    gpu_image ll = {0};
    if (envmap_sky_generate(&envmap_sky_default, b->smoke ? 256 : 1024, &img)) goto out;
    if (sh_gpu_upload_latlong(b->ctx, &img, "bench.latlong", &ll) == BN_OK) {
        if (b->smoke) {
            measure_size(b, &p, &ll, 16, false);
        } else {
            const uint32_t sizes[] = {8, 16, 32, 64, 128};
            for (size_t i = 0; i < sizeof sizes / sizeof *sizes; i++) measure_size(b, &p, &ll, sizes[i], sizes[i] >= 64);
        }
    }
    gpu_image_destroy(b->ctx, &ll);
    image_free(&img);
out:
    haar_light_pass_destroy(b->ctx, &p);
}
