// The RSM's clean-image defaults (docs/rsm.md, "Clean images"): the edge-stopping a-trous filter of the irradiance
// and the interleaved pattern, with validation (and synchronization validation) on.
//  CPU:  the filter's C twin (rsm_filter_cpu) against what a normalised, symmetric, geometry-stopped kernel must do,
//        by brute force on synthetic sample grids: a constant is kept to rounding, a planar ramp is kept in the
//        interior, nothing crosses a depth step or a 90 degree corner, and the sum over a flat noisy region moves by
//        no more than its boundary terms allow.
//  GPU:  one filter pass on the device equals the C twin on read-back low-resolution samples of the Cornell box
//        (steps 1, 2, 4); the default image's error against the converged image (every texel, F = 1) is within the
//        bound its own noise and bias give, and below the unfiltered image's; the flicker bound of test_rsm.c holds
//        with the filter on.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "gpu_test.h"
#include "support/rsm_eval.h"
#include "support/rsm_render.h"

static gpu_context ctx;
static uint64_t rng = 0x2545f4914f6cdd1dull;
static double uniform01(void)
{
    rng ^= rng << 13, rng ^= rng >> 7, rng ^= rng << 17;
    return (double)(rng >> 11) * (1.0 / 9007199254740992.0);
}

// ---- CPU: the C twin on synthetic grids ----------------------------------------------------------------------------

enum { GW = 24, GH = 16, GF = 4 };
static const float GPIX = 0.004f; // world size of a pixel at unit distance (a 40 degree view at 180 pixels)

static rsm_filter_push grid_push(uint32_t step)
{
    return (rsm_filter_push){.size = {GW, GH, step, GF}, .camera = {0, 0, 0, GPIX},
                             .sigma = {RSM_DEFAULT_FILTER_NORMAL, RSM_DEFAULT_FILTER_PLANE, 0, 0}};
}

// Sample (x, y) of a plane facing the camera at depth d, the samples F pixels apart as the camera sees them.
static rsm_lowres_sample plane_sample(int x, int y, float d, float E)
{
    float sp = GPIX * d * GF;
    return (rsm_lowres_sample){.irradiance = {E, 0.5f * E, 0.25f * E, 1}, .position = {(x - GW / 2) * sp, (y - GH / 2) * sp, -d, 1},
                               .normal = {0, 0, 1, 0}};
}

static void filter_passes(rsm_lowres_sample *g, int passes)
{
    rsm_lowres_sample tmp[GW * GH];
    for (int k = 0; k < passes; k++) {
        rsm_filter_push p = grid_push(1u << k);
        rsm_filter_cpu(g, tmp, NULL, NULL, &p);
        memcpy(g, tmp, sizeof tmp);
    }
}

static void test_twin_synthetic(void)
{
    rsm_lowres_sample g[GW * GH], in[GW * GH];
    // A constant stays itself: out = sum w E / sum w with 25 terms, each sum rounding by at most 25 x 2^-24
    // relative (1.5e-6), so 4e-6 relative after the division.
    for (int y = 0; y < GH; y++)
        for (int x = 0; x < GW; x++) g[y * GW + x] = plane_sample(x, y, 2.5f, 0.7f);
    filter_passes(g, 3);
    double worst = 0;
    for (int i = 0; i < GW * GH; i++) worst = fmax(worst, fabs(g[i].irradiance.x - 0.7) / 0.7);
    printf("constant: worst relative change %.2e after 3 passes\n", worst);
    CHECK(worst <= 4e-6, "%g", worst);
    // A planar ramp E = 1 + 0.02 x stays itself where all 25 taps are inside the grid: the weights are symmetric
    // (they depend on |n.d| and |d|^2), so sum w (E_c + g dx) / sum w = E_c. Rounding as above on values up to 1.5.
    for (int step = 1; step <= 4; step *= 2) {
        for (int y = 0; y < GH; y++)
            for (int x = 0; x < GW; x++) g[y * GW + x] = in[y * GW + x] = plane_sample(x, y, 2.5f, 1.0f + 0.02f * x);
        rsm_filter_push p = grid_push((uint32_t)step);
        rsm_filter_cpu(in, g, NULL, NULL, &p);
        worst = 0;
        for (int y = 2 * step; y < GH - 2 * step; y++)
            for (int x = 2 * step; x < GW - 2 * step; x++)
                worst = fmax(worst, fabs(g[y * GW + x].irradiance.x - in[y * GW + x].irradiance.x) / in[y * GW + x].irradiance.x);
        printf("ramp, step %d: worst relative change in the interior %.2e\n", step, worst);
        CHECK(worst <= 1e-5, "step %d: %g", step, worst);
    }
    // A depth step: the left half at 2 m (E = 1), the right half at 3 m behind it (E = 5), both facing the camera. A tap
    // across the step lies 1 m off the centre's plane, against a tolerance of one footprint (F step pixels, 3-13 cm
    // here): its weight exp(-(1 m / fp)^2) is 0 in float, so the left half stays 1 and the right half 5, to rounding.
    // A 90 degree corner (the top half a floor, normal +Y): max(0, n_p.n_q)^k = 0 across it.
    for (int kind = 0; kind < 2; kind++) {
        for (int y = 0; y < GH; y++)
            for (int x = 0; x < GW; x++) {
                bool a = kind == 0 ? x < GW / 2 : y < GH / 2;
                g[y * GW + x] = plane_sample(x, y, kind == 0 && !a ? 3.0f : 2.0f, a ? 1.0f : 5.0f);
                if (kind == 1 && a) g[y * GW + x].normal = (gvec4){0, 1, 0, 0};
            }
        filter_passes(g, 3);
        worst = 0;
        for (int y = 0; y < GH; y++)
            for (int x = 0; x < GW; x++) {
                bool a = kind == 0 ? x < GW / 2 : y < GH / 2;
                double want = a ? 1.0 : 5.0;
                worst = fmax(worst, fabs(g[y * GW + x].irradiance.x - want) / want);
            }
        printf("%s: worst relative change %.2e after 3 passes\n", kind == 0 ? "depth step" : "corner", worst);
        CHECK(worst <= 4e-6, "%s: %g", kind == 0 ? "depth step" : "corner", worst);
    }
    // Energy on a flat region: the filter is linear in E (its weights depend on geometry only), out = M E with rows
    // of M summing to 1, so sum out - sum in = sum_q (c_q - 1) E_q with c_q the column sums, and sum_q (c_q - 1) = 0.
    // For E_q = mu + noise of standard deviation sigma (independent), the change has standard deviation
    // sigma sqrt(sum (c_q - 1)^2): the boundary samples (c_q != 1) are what moves energy. We compute c_q by brute force
    // (the twin on every impulse) and bound the change by 4 of those standard deviations plus rounding.
    static double c[GW * GH];
    for (int q = 0; q < GW * GH; q++) {
        for (int i = 0; i < GW * GH; i++) in[i] = plane_sample(i % GW, i / GW, 2.5f, i == q ? 1.0f : 0.0f);
        rsm_filter_push p = grid_push(2);
        rsm_filter_cpu(in, g, NULL, NULL, &p);
        c[q] = 0;
        for (int i = 0; i < GW * GH; i++) c[q] += g[i].irradiance.x;
    }
    double dev = 0, sigma = 0.5 / sqrt(3.0); // uniform on [0.5, 1.5]
    for (int q = 0; q < GW * GH; q++) dev += (c[q] - 1) * (c[q] - 1);
    double sum_in = 0, sum_out = 0;
    for (int i = 0; i < GW * GH; i++) {
        in[i] = plane_sample(i % GW, i / GW, 2.5f, (float)(0.5 + uniform01()));
        sum_in += in[i].irradiance.x;
    }
    rsm_filter_push p = grid_push(2);
    rsm_filter_cpu(in, g, NULL, NULL, &p);
    for (int i = 0; i < GW * GH; i++) sum_out += g[i].irradiance.x;
    double bound = 4 * sigma * sqrt(dev) + 1e-5 * sum_in;
    printf("energy: sum %.4f -> %.4f (%.2e relative), bound %.4f (boundary terms sqrt(sum (c-1)^2) = %.3f)\n", sum_in, sum_out,
           fabs(sum_out - sum_in) / sum_in, bound, sqrt(dev));
    CHECK(fabs(sum_out - sum_in) <= bound, "%g vs bound %g", fabs(sum_out - sum_in), bound);
    // and the interior of a flat region keeps its energy: away from the boundary every c_q is 1 (a symmetric kernel).
    double interior = 0;
    for (int y = 8; y < GH - 8; y++)
        for (int x = 8; x < GW - 8; x++) interior = fmax(interior, fabs(c[y * GW + x] - 1));
    CHECK(interior <= 1e-3, "%g", interior);
}

// ---- GPU ----------------------------------------------------------------------------------------------------------

static rsm_settings defaults(uint32_t w, uint32_t h)
{
    return (rsm_settings){.width = w, .height = h, .rsm_size = 64, .samples = RSM_DEFAULT_SAMPLES, .r_max = RSM_DEFAULT_RMAX,
                          .indirect_scale = 1, .lowres = RSM_DEFAULT_LOWRES, .store_indirect = true,
                          .direct = {.shadow_size = 256, .pcf_radius = 1}};
}

// One pass on the device against the twin, on the low-resolution samples of a frame rendered without the filter.
// Tolerance: the weights carry the device's exp and pow, which Vulkan allows 3 + 2|x| ulp (exp) and exp2(k log2 c)
// with log2 good to 2^-21 absolute (pow): k = 32 gives 1.5e-5 relative on the normal weight, exp(-x) at x <= 20
// 2.6e-6; a relative error e on every weight moves a normalised mean by at most 2 e max|E|: 4e-5 max|E|.
static void test_twin_gpu(rsm_testbed *t)
{
    rsm_settings s = defaults(160, 90);
    s.filter = RSM_FILTER_NONE;
    s.pattern = RSM_PATTERN_INTERLEAVED;
    rsm_renderer r;
    CHECK(rsm_create(&ctx, &t->gs, &s, &r) == BN_OK);
    rsm_frame f;
    CHECK(rsm_frame_render(&ctx, &r, &t->gs, &t->env, &t->cam, &f) == BN_OK);
    rsm_frame_free(&f);
    uint32_t w = r.lowres_width, h = r.lowres_height, n = w * h;
    rsm_lowres_sample *in = calloc(n, sizeof *in), *gpu = calloc(n, sizeof *gpu), *cpu = calloc(n, sizeof *cpu);
    CHECK(gpu_buffer_readback(&ctx, &r.lowres, 0, in, n * sizeof *in) == BN_OK);
    double emax = 0;
    uint32_t covered = 0;
    for (uint32_t i = 0; i < n; i++) emax = fmax(emax, fmax(in[i].irradiance.x, fmax(in[i].irradiance.y, in[i].irradiance.z))), covered += in[i].irradiance.w != 0;
    CHECK(covered > n / 2, "%u of %u", covered, n);
    // rsm_create made the ping-pong partner with the filter off at its minimum size: a buffer of the grid's size.
    gpu_buffer dst;
    CHECK(gpu_buffer_create(&ctx, &(gpu_buffer_desc){.name = "test.filter_dst", .size = n * sizeof *in, .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT}, &dst) == BN_OK);
    for (uint32_t step = 1; step <= 4; step *= 2) {
        VkCommandBuffer cmd = gpu_cmd_begin(&ctx, "test.filter");
        rsm_record_filter_pass(&ctx, cmd, &r, &t->cam, &r.lowres, &dst, w, h, step);
        gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT, VK_PIPELINE_STAGE_2_COPY_BIT,
                           VK_ACCESS_2_TRANSFER_READ_BIT);
        CHECK(gpu_cmd_submit_wait(&ctx, cmd, NULL) == BN_OK);
        CHECK(gpu_buffer_readback(&ctx, &dst, 0, gpu, n * sizeof *gpu) == BN_OK);
        rsm_filter_push p = rsm_filter_params(&r.settings, &t->cam, w, h, step, NULL);
        rsm_filter_cpu(in, cpu, NULL, NULL, &p);
        double worst = 0, changed = 0;
        for (uint32_t i = 0; i < n; i++) {
            const float *a = &gpu[i].irradiance.x, *b = &cpu[i].irradiance.x, *o = &in[i].irradiance.x;
            for (int k = 0; k < 4; k++) worst = fmax(worst, fabs(a[k] - b[k]));
            for (int k = 0; k < 3; k++) changed = fmax(changed, fabs(b[k] - o[k]));
        }
        printf("GPU = C twin, step %u: worst difference %.2e of max E %.3g (the pass changed E by up to %.3g)\n", step, worst, emax, changed);
        CHECK(worst <= 4e-5 * emax, "step %u: %g", step, worst);
        CHECK(changed > 1e-3 * emax, "step %u: the pass did nothing", step); // the comparison is not vacuous
    }
    gpu_buffer_destroy(&ctx, &dst);
    free(in), free(gpu), free(cpu);
    rsm_destroy(&ctx, &r);
}

// Per pixel and channel, the spread over K global rotations of the pattern (the estimator's random error), pooled
// relative to the mean: sigma of test_rsm.c's flicker test. mean_out (optional) gets the mean image's indirect layer.
static double random_error(rsm_testbed *t, const rsm_settings *s, int K, rsm_frame *mean_out)
{
    size_t npx = (size_t)s->width * s->height;
    double *s1 = calloc(npx * 3, sizeof(double)), *s2 = calloc(npx * 3, sizeof(double));
    rsm_frame f = {0};
    for (int k = 0; k < K; k++) {
        rsm_settings rk = *s;
        rk.rotation_turns = (float)uniform01();
        if (k) rsm_frame_free(&f);
        if (!rsm_test_render(&ctx, t, &rk, &f)) break;
        for (size_t i = 0; i < npx * 3; i++) {
            double v = f.indirect[4 * (i / 3) + i % 3];
            s1[i] += v, s2[i] += v * v;
        }
    }
    double var = 0, mean = 0;
    size_t cnt = 0;
    for (size_t i = 0; f.indirect && i < npx * 3; i++) {
        if (f.position[4 * (i / 3) + 3] == 0 || f.albedo[4 * (i / 3) + 3] == 0) continue;
        double m = s1[i] / K;
        var += fmax(0, s2[i] / K - m * m) * K / (K - 1), mean += m, cnt++;
    }
    if (mean_out && f.indirect) {
        for (size_t i = 0; i < npx * 3; i++) f.indirect[4 * (i / 3) + i % 3] = (float)(s1[i] / K);
        *mean_out = f;
    } else {
        rsm_frame_free(&f);
    }
    free(s1), free(s2);
    return cnt && mean > 0 ? sqrt(var / cnt) / (mean / cnt) : 0;
}

// The default image against the converged one (every texel, F = 1, the same map). Its error is the bias of the
// filtered estimator (truncation to r_max, interpolation, the filter's blur: what the mean over K rotations keeps,
// up to that mean's own noise sigma / sqrt(K)) plus the image's random error sigma: e^2 <= e_mean^2 + sigma^2 (1 + 1/K)
// for independent parts, 25 % for the correlation between the two over pixels. The filter must also do its job:
// the random error at most 0.7 of the unfiltered image's, and the error below the unfiltered image's. Why 0.7: even a
// cell in a corner of its surface keeps the 3 x 3 quarter of the first pass's taps, whose weights (B3 times the world
// distance term at the default plane tolerance: 0.375, 0.195, 0.023 per axis) average 3.9 independent patterns;
// the bilinear upsampling of the unfiltered image already averages up to 2 of them: sqrt(2 / 3.9) = 0.72.
// At 640x360, the size the defaults are for (at 160x90 a 5 x 5 kernel on the F = 4 grid spans a quarter of a wall
// and its blur outweighs the noise it removes); S = 64 keeps the exhaustive sum affordable.
static void test_default_error(rsm_testbed *t)
{
    rsm_settings conv = defaults(640, 360);
    conv.samples = 0, conv.lowres = 1;
    rsm_frame C, D, U, M;
    if (!rsm_test_render(&ctx, t, &conv, &C)) return;
    rsm_settings d = defaults(640, 360), u = d;
    u.filter = RSM_FILTER_NONE;
    if (!rsm_test_render(&ctx, t, &d, &D) || !rsm_test_render(&ctx, t, &u, &U)) return;
    const int K = 6;
    double sigma_d = random_error(t, &d, K, &M), sigma_u = random_error(t, &u, K, NULL);
    double e_d = rsm_indirect_rel_rms(&D, &C), e_u = rsm_indirect_rel_rms(&U, &C), e_mean = rsm_indirect_rel_rms(&M, &C);
    double bound = 1.25 * sqrt(e_mean * e_mean + sigma_d * sigma_d * (1.0 + 1.0 / K));
    printf("default image (640x360, S 64): error %.4f (unfiltered %.4f); random error %.4f (unfiltered %.4f); mean of %d "
           "rotations %.4f; bound %.4f\n", e_d, e_u, sigma_d, sigma_u, K, e_mean, bound);
    CHECK(e_d <= bound, "%g > %g", e_d, bound);
    CHECK(sigma_d <= 0.7 * sigma_u, "%g vs %g", sigma_d, sigma_u);
    CHECK(e_d < e_u, "%g vs %g", e_d, e_u);
    rsm_frame_free(&C), rsm_frame_free(&D), rsm_frame_free(&U), rsm_frame_free(&M);
}

// test_rsm.c's flicker bound with the filter on (the defaults, at F = 1 and F = 4): the spot turns by 0.25 degrees;
// the change of the image on the static pixels is at most that of the exhaustive sum plus sqrt 2 times the image's
// random error sigma (two frames' random errors at most independent), plus 25 % for the map's re-rasterisation.
static double filtered_sigma(rsm_testbed *t, const rsm_settings *rs, const rsm_frame *a, void *arg)
{
    (void)a, (void)arg;
    return random_error(t, rs, 4, NULL);
}

static void test_flicker_filtered(rsm_testbed *t, scene *s)
{
    for (int F = 1; F <= 4; F += 3) {
        rsm_settings rs = defaults(80, 45);
        rs.lowres = (uint32_t)F;
        if (!rsm_check_flicker(&ctx, t, s, &rs, filtered_sigma, NULL, F == 1 ? "with the filter, F = 1" : "with the filter, F = 4")) break;
    }
}

int main(void)
{
    test_twin_synthetic();
    gpu_test_init(&ctx, true);
    scene s;
    CHECK(scene_builtin("cornell", &s) == BN_OK);
    rsm_testbed t;
    // No CPU reference is needed here (stride = the width: one receiver; coarse cells).
    CHECK(rsm_testbed_init(&t, &ctx, &s, 160, 90, 160, 0.5) == BN_OK);
    test_twin_gpu(&t);
    rsm_testbed_finish(&t, &ctx);
    CHECK(rsm_testbed_init(&t, &ctx, &s, 640, 360, 640, 0.5) == BN_OK);
    test_default_error(&t);
    rsm_testbed_finish(&t, &ctx);
    CHECK(rsm_testbed_init(&t, &ctx, &s, 80, 45, 80, 0.5) == BN_OK);
    test_flicker_filtered(&t, &s);
    rsm_testbed_finish(&t, &ctx);
    scene_free(&s);
    gpu_test_finish(&ctx);
    return check_report();
}
