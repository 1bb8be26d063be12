// Flux importance sampling of the RSM (--sampling flux, docs/rsm.md "Importance sampling"), with validation on:
//  - the GPU passes equal their C twin: the prefix sums, the drawn texels, and the gather's flux branch pixel by pixel;
//  - the estimator is unbiased against the every-texel sum: region sums over many random offsets within k sigma of
//    the sum, and per pixel the mean squared z-score near 1, also at an r_max whose disc misses texels (where the
//    pattern alone is biased, which the same statistic shows);
//  - near the ceiling of the spot-lit box (the ceiling and the walls above 1.6 m, lit only by far reflectors), the
//    default image against the CPU one-bounce reference: within 10 %;
//  - stability: the flicker bound of test_rsm.c / test_rsm_filter.c, and the grazing-light case, in the new mode.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "gpu_test.h"
#include "support/rsm_eval.h"
#include "support/rsm_render.h"

static gpu_context ctx;
static uint64_t rng = 0x9e3779b97f4a7c15ull;
static double uniform01(void)
{
    rng = rng * 6364136223846793005ull + 1442695040888963407ull;
    return (double)(rng >> 11) * (1.0 / 9007199254740992.0);
}

static rsm_settings flux_settings(uint32_t w, uint32_t h)
{
    return (rsm_settings){.width = w, .height = h, .rsm_size = 32, .samples = 32, .r_max = RSM_DEFAULT_RMAX, .indirect_scale = 1,
                          .lowres = 1, .store_indirect = true, .pattern = RSM_PATTERN_INTERLEAVED, .filter = RSM_FILTER_NONE,
                          .sampling = RSM_SAMPLING_FLUX, .direct = {.shadow_size = 256, .pcf_radius = 1}};
}

static bool covered(const rsm_frame *f, size_t i) { return f->position[4 * i + 3] != 0 && f->albedo[4 * i + 3] != 0; }

// ---- the C twin --------------------------------------------------------------------------------------------------

// Tolerances: the prefix sums add the same floats in the same order on both sides; the device may fuse the
// luminance's multiply-adds (one rounding less per texel: 2^-24 relative per term), so a prefix of n terms can
// differ by n 2^-24 of the row's total, <= 2e-6 for S = 32 rows and 32 rows per layer. The drawn texels then agree
// except where a target lies within that distance of a prefix (a handful of the N_f). The gather is compared on the
// GPU's own drawn texels, so only its float arithmetic differs (1e-4 relative, as test_rsm.c's mirror test: a
// pattern sample whose cos/sin rounds onto the neighbouring texel may differ more, a few pixels in a thousand).
static void test_twin(rsm_testbed *t)
{
    rsm_settings rs = flux_settings(48, 27);
    rs.rotation_turns = 0.37f, rs.jitter_turns = 0.61f;
    rsm_renderer r;
    CHECK(rsm_create(&ctx, &t->gs, &rs, &r) == BN_OK);
    rsm_frame f;
    CHECK(rsm_frame_render(&ctx, &r, &t->gs, &t->env, &t->cam, &f) == BN_OK);
    CHECK(rsm_frame_nonfinite(&f) == 0);
    rsm_layer_cpu m;
    CHECK(rsm_layer_read(&ctx, &r, 0, &m) == BN_OK);
    uint32_t S = rs.rsm_size, nf = r.flux_nf, np = r.flux_np;
    CHECK(np == 16 && nf == 16, "split %u + %u", np, nf);
    size_t nc = rsm_flux_cdf_count(S, 1);
    float *cdf_gpu = malloc(nc * 4), *cdf_cpu = malloc(nc * 4);
    uint32_t(*drawn_gpu)[4] = malloc(16 * (1 + RSM_FLUX_SETS * nf)), (*drawn_cpu)[4] = malloc(16 * RSM_FLUX_SETS * nf);
    CHECK(gpu_buffer_readback(&ctx, &r.flux_cdf, 0, cdf_gpu, nc * 4) == BN_OK);
    CHECK(gpu_buffer_readback(&ctx, &r.flux_samples, 0, drawn_gpu, 16 * (1 + RSM_FLUX_SETS * nf)) == BN_OK);
    rsm_flux_build_cpu(&m, 1, cdf_cpu);
    float total_cpu, total_gpu;
    memcpy(&total_gpu, &drawn_gpu[0][0], 4);
    rsm_flux_draw_cpu(cdf_cpu, S, 1, nf, rs.rotation_turns, rs.jitter_turns, drawn_cpu, &total_cpu);
    double worst = 0;
    for (size_t i = 0; i < nc; i++) worst = fmax(worst, fabs(cdf_gpu[i] - cdf_cpu[i]));
    CHECK(total_cpu > 0 && worst <= 2e-6 * total_cpu, "prefix sums differ by %g of %g", worst, total_cpu);
    int same = 0;
    for (uint32_t k = 0; k < RSM_FLUX_SETS * nf; k++) same += !memcmp(drawn_cpu[k], drawn_gpu[1 + k], 8);
    printf("twin: prefix sums within %.2e of the total %.4g; drawn texels %d of %u identical\n", worst / total_cpu, total_cpu, same,
           RSM_FLUX_SETS * nf);
    CHECK(same >= (int)(RSM_FLUX_SETS * nf) - 4, "%d", same);
    float(*table)[4] = calloc(RSM_MAX_SAMPLES, sizeof *table);
    rsm_sample_table(np, table);
    int compared = 0, off = 0;
    for (uint32_t y = 0; y < 27; y++)
        for (uint32_t x = 0; x < 48; x++) {
            size_t i = (size_t)y * 48 + x;
            if (!covered(&f, i)) continue;
            const float *p = f.position + 4 * i, *nn = f.normal + 4 * i, *al = f.albedo + 4 * i;
            double E[3];
            rsm_gather_flux_cpu(&m, 1, (const float(*)[4])table, np, nf, rs.r_max, (const uint32_t(*)[4])(drawn_gpu + 1), total_gpu,
                                RSM_FLAG_INTERLEAVE | RSM_FLAG_FLUX, rs.rotation_turns, rs.jitter_turns, x, y, v3(p[0], p[1], p[2]),
                                v3_norm(v3(nn[0], nn[1], nn[2])), E);
            for (int c = 0; c < 3; c++) {
                if (al[c] < 0.05f) continue;
                double gpu = f.indirect[4 * i + c] / (al[c] / M_PI);
                compared++;
                off += fabs(gpu - E[c]) > 1e-4 * fmax(E[c], 1e-6);
            }
        }
    printf("twin: gather, %d values, %d beyond 1e-4\n", compared, off);
    CHECK(compared > 1000 && off <= compared / 100, "%d of %d", off, compared);
    free(table), free(cdf_gpu), free(cdf_cpu), free(drawn_gpu), free(drawn_cpu);
    rsm_layer_free(&m);
    rsm_frame_free(&f);
    rsm_destroy(&ctx, &r);
}

// ---- unbiasedness ------------------------------------------------------------------------------------------------

// K frames with independent uniform offsets (rotation_turns, jitter_turns): every sample is then uniform in its
// stratum, so each frame is an unbiased estimate of the every-texel sum (docs/rsm.md). Two statistics, from the K
// frames alone: (1) each region's sum over pixels, K independent values: its mean lies within 4 standard errors
// (s / sqrt K, s their spread) of the exhaustive sum, plus 1e-4 relative for float rounding (two-sided 4 sigma:
// 6e-5 false-alarm rate for Gaussian means, and a t-distribution with K - 1 = 31 degrees of freedom is close);
// (2) per pixel and channel z = (mean - exhaustive) / (s / sqrt K): for an unbiased estimator E z^2 = (K - 1) /
// (K - 3) = 1.07; the pixels share the frame's samples, so their mean z^2 scatters more than independent ones would:
// bounded at 1.6. A bias of a few standard errors per pixel shows as mean z^2 >> 2 (the pattern alone at r_max 0.3
// below, whose disc misses texels). Returns the mean z^2.
static double unbiased_case(rsm_testbed *t, const rsm_settings *base, const char *label, bool assert_unbiased)
{
    const int K = 32;
    rsm_settings ex = *base;
    ex.samples = 0;
    rsm_frame X;
    if (!rsm_test_render(&ctx, t, &ex, &X)) return 0;
    size_t npx = (size_t)base->width * base->height;
    double *s1 = calloc(npx * 3, sizeof(double)), *s2 = calloc(npx * 3, sizeof(double));
    double reg[RSM_REGION_COUNT][2] = {{0}}, reg_ex[RSM_REGION_COUNT] = {0};
    for (size_t i = 0; i < npx; i++) {
        int rg = t->rcv.surface[i] >= 0 ? (int)rsm_region_of_surface(t->s, t->rcv.surface[i]) : RSM_REGION_OTHER;
        if (covered(&X, i)) for (int c = 0; c < 3; c++) reg_ex[rg] += X.indirect[4 * i + c];
    }
    // One renderer, its offsets changed between frames (fill_params reads them every frame).
    rsm_renderer rr;
    if (rsm_create(&ctx, &t->gs, base, &rr) != BN_OK) {
        CHECK(false, "rsm_create");
        rsm_frame_free(&X);
        free(s1), free(s2);
        return 0;
    }
    for (int k = 0; k < K; k++) {
        rr.settings.rotation_turns = (float)uniform01(), rr.settings.jitter_turns = (float)uniform01();
        rsm_frame f;
        if (rsm_frame_render(&ctx, &rr, &t->gs, &t->env, &t->cam, &f) != BN_OK || rsm_frame_nonfinite(&f)) {
            CHECK(false, "frame %d", k);
            break;
        }
        double sum[RSM_REGION_COUNT] = {0};
        for (size_t i = 0; i < npx; i++) {
            if (!covered(&X, i)) continue;
            int rg = t->rcv.surface[i] >= 0 ? (int)rsm_region_of_surface(t->s, t->rcv.surface[i]) : RSM_REGION_OTHER;
            for (int c = 0; c < 3; c++) {
                double v = f.indirect[4 * i + c];
                s1[3 * i + c] += v, s2[3 * i + c] += v * v, sum[rg] += v;
            }
        }
        for (int rg = 0; rg < RSM_REGION_COUNT; rg++) reg[rg][0] += sum[rg], reg[rg][1] += sum[rg] * sum[rg];
        rsm_frame_free(&f);
    }
    rsm_destroy(&ctx, &rr);
    double z2 = 0, worst_dev = 0;
    size_t n = 0;
    for (size_t i = 0; i < npx * 3; i++) {
        double m = s1[i] / K, var = fmax(0, s2[i] / K - m * m) * K / (K - 1), ref = X.indirect[4 * (i / 3) + i % 3];
        if (!covered(&X, i / 3) || !(ref > 0) || !(var > 1e-12 * ref * ref)) continue;
        z2 += (m - ref) * (m - ref) / (var / K), n++;
    }
    z2 = n ? z2 / n : 0;
    printf("%s: per pixel mean z^2 %.3f over %zu values;", label, z2, n);
    for (int rg = 0; rg <= RSM_REGION_BOXES; rg++) {
        if (!(reg_ex[rg] > 0)) continue;
        double m = reg[rg][0] / K, sd = sqrt(fmax(0, reg[rg][1] / K - m * m) * K / (K - 1)), se = sd / sqrt(K);
        double dev = fabs(m - reg_ex[rg]);
        worst_dev = fmax(worst_dev, dev / (se + 1e-300));
        printf(" %s %.4f +- %.4f (sd %.3f)", rsm_region_names[rg], m / reg_ex[rg], se / reg_ex[rg], sd / reg_ex[rg]);
        if (assert_unbiased) CHECK(dev <= 4 * se + 1e-4 * reg_ex[rg], "%s %s: %g vs %g +- %g", label, rsm_region_names[rg], m, reg_ex[rg], se);
    }
    printf("\n");
    if (assert_unbiased) CHECK(n > 1000 && z2 <= 1.6, "%s: mean z^2 %g over %zu", label, z2, n);
    free(s1), free(s2);
    rsm_frame_free(&X);
    return z2;
}

static void test_unbiased(rsm_testbed *t)
{
    rsm_settings a = flux_settings(48, 27);
    unbiased_case(t, &a, "flux, r_max 0.85, interleaved", true);
    a.r_max = 0.3f;
    unbiased_case(t, &a, "flux, r_max 0.3, interleaved", true);
    // The filter and the interpolation are linear in the gathered values, but they mix pixels with different
    // expectations (blur): that is bias against the every-texel image by design, measured by rsm_clean, so here
    // only the unfiltered estimator is tested; the pattern alone at r_max 0.3 shows what a biased estimator gives.
    rsm_settings p = flux_settings(48, 27);
    p.sampling = RSM_SAMPLING_PATTERN, p.r_max = 0.3f;
    double z2 = unbiased_case(t, &p, "pattern alone, r_max 0.3 (truncated)", false);
    CHECK(z2 > 4, "the statistic does not see the pattern's truncation: %g", z2);
}

// ---- near the ceiling, at the defaults ---------------------------------------------------------------------------

// The ceiling and the walls above 1.6 m of the built-in box: the spot, 2 cm under the ceiling, lights neither (the
// walls are lit below 1.28 m); their light comes from the floor and the lower walls, far from their projections in
// the spot's map (behind the light: its centre; beside it: the border). The mean ratio of the default image (640x360,
// N 224, F 4, atrous:2, r_max 0.85, S 256) to the CPU one-bounce reference (without indirect visibility: what RSM
// computes) over the region, for both samplings. The bound, 10 %, is the target; what else is in the ratio:
// the map's own error (every texel: 0.1 % ceiling, 0.4 % walls, test_rsm.c), the reference's (< 1 % at 6 cm
// cells) and the frame's noise on a region mean (printed: the spread over 3 offsets).
typedef struct near_result {
    double ratio[3]; // ceiling, top of the walls, both
    double lo, p05, p50, p95; // per receiver
} near_result;

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

// sampling 0: the defaults of 2026-12-14 (N 160, r_max 0.7, fixed pattern, no filter), for the report.
static void near_ceiling_ratio(rsm_testbed *t, const uint8_t *mask, uint32_t sampling, float turns, near_result *out)
{
    rsm_settings rs = {.width = 640, .height = 360, .indirect_scale = 1, .store_indirect = true, .sampling = sampling,
                       .samples = RSM_DEFAULT_SAMPLES, .rotation_turns = turns, .jitter_turns = 0.5f * turns,
                       .direct = {.shadow_size = 256, .pcf_radius = 1}};
    if (!sampling)
        rs.sampling = RSM_SAMPLING_PATTERN, rs.samples = 160, rs.r_max = 0.7f, rs.pattern = RSM_PATTERN_FIXED, rs.filter = RSM_FILTER_NONE;
    rsm_frame f;
    memset(out, 0, sizeof *out);
    if (!rsm_test_render(&ctx, t, &rs, &f)) return;
    rsm_error e;
    rsm_compare(t->s, &t->rcv, t->E_ref, &f, 1.0, mask, &e);
    double g[2] = {e.gpu_mean[RSM_REGION_CEILING] * e.pixels[RSM_REGION_CEILING], e.gpu_mean[RSM_REGION_WALLS] * e.pixels[RSM_REGION_WALLS]};
    double r[2] = {e.ref_mean[RSM_REGION_CEILING] * e.pixels[RSM_REGION_CEILING], e.ref_mean[RSM_REGION_WALLS] * e.pixels[RSM_REGION_WALLS]};
    CHECK(e.pixels[RSM_REGION_CEILING] >= 20 && e.pixels[RSM_REGION_WALLS] >= 20, "%u / %u receivers", e.pixels[RSM_REGION_CEILING],
          e.pixels[RSM_REGION_WALLS]);
    // Per receiver (channels summed): the spread of the ratio, for the report.
    double *q = malloc(t->rcv.width * t->rcv.height * sizeof *q);
    size_t nq = 0;
    for (size_t i = 0; i < (size_t)t->rcv.width * t->rcv.height; i++) {
        if (!mask[i] || t->rcv.surface[i] < 0 || !covered(&f, i)) continue;
        const float *rho = t->s->materials[t->s->surfaces[t->rcv.surface[i]].material].base_color;
        double a = 0, b = 0;
        for (int c = 0; c < 3; c++) a += f.indirect[4 * i + c], b += rho[c] / M_PI * t->E_ref[3 * i + c];
        if (b > 0) q[nq++] = a / b;
    }
    qsort(q, nq, sizeof *q, cmp_double);
    if (nq) out->p05 = q[nq / 20], out->p50 = q[nq / 2], out->p95 = q[nq - 1 - nq / 20], out->lo = q[0];
    free(q);
    for (int k = 0; k < 2; k++) out->ratio[k] = r[k] > 0 ? g[k] / r[k] : 0;
    out->ratio[2] = r[0] + r[1] > 0 ? (g[0] + g[1]) / (r[0] + r[1]) : 0;
    rsm_frame_free(&f);
}

static void test_near_ceiling(rsm_testbed *t)
{
    size_t npx = (size_t)t->rcv.width * t->rcv.height;
    uint8_t *mask = calloc(npx, 1);
    // The top fifth of the box: the ceiling's height and the floor's from the receivers (the built-in box: 1.6 m).
    double top = -1e30, bottom = 1e30;
    for (size_t i = 0; i < npx; i++) {
        if (t->rcv.surface[i] < 0) continue;
        int rg = (int)rsm_region_of_surface(t->s, t->rcv.surface[i]);
        if (rg == RSM_REGION_CEILING) top = fmax(top, t->rcv.position[3 * i + 1]);
        if (rg == RSM_REGION_FLOOR) bottom = fmin(bottom, t->rcv.position[3 * i + 1]);
    }
    double y0 = top - 0.2 * (top - bottom);
    for (size_t i = 0; i < npx; i++) mask[i] = t->rcv.surface[i] >= 0 && t->rcv.position[3 * i + 1] >= y0;
    const float turns[3] = {0.0f, 0.28f, 0.53f};
    near_result old;
    near_ceiling_ratio(t, mask, 0, 0.0f, &old);
    printf("near the ceiling, the defaults of 2026-12-14: ceiling %.3f, walls %.3f, both %.3f; per receiver min %.3f, 5 %% %.3f, "
           "median %.3f\n", old.ratio[0], old.ratio[1], old.ratio[2], old.lo, old.p05, old.p50);
    for (uint32_t sm = RSM_SAMPLING_PATTERN; sm <= RSM_SAMPLING_FLUX; sm++) {
        near_result nr[3];
        double lo = 1e9, hi = 0;
        for (int k = 0; k < 3; k++) {
            near_ceiling_ratio(t, mask, sm, turns[k], &nr[k]);
            lo = fmin(lo, nr[k].ratio[2]), hi = fmax(hi, nr[k].ratio[2]);
        }
        printf("near the ceiling, defaults, %s sampling: RSM / reference ceiling %.3f, walls in the top fifth %.3f, both %.3f "
               "(offsets 0.28 / 0.53: both %.3f / %.3f)\n", sm == RSM_SAMPLING_FLUX ? "flux" : "pattern", nr[0].ratio[0], nr[0].ratio[1],
               nr[0].ratio[2], nr[1].ratio[2], nr[2].ratio[2]);
        printf("  per receiver: min %.3f, 5 %% %.3f, median %.3f, 95 %% %.3f\n", nr[0].lo, nr[0].p05, nr[0].p50, nr[0].p95);
        if (sm == RSM_SAMPLING_FLUX)
            for (int k = 0; k < 3; k++)
                for (int c = 0; c < 3; c++) CHECK(fabs(nr[k].ratio[c] - 1) <= 0.10, "offset %d, part %d: %g", k, c, nr[k].ratio[c]);
        (void)lo, (void)hi;
    }
    free(mask);
}

// ---- stability ---------------------------------------------------------------------------------------------------

static rsm_settings flux_defaults(uint32_t w, uint32_t h)
{
    return (rsm_settings){.width = w, .height = h, .rsm_size = 64, .samples = RSM_DEFAULT_SAMPLES, .r_max = RSM_DEFAULT_RMAX,
                          .indirect_scale = 1, .lowres = RSM_DEFAULT_LOWRES, .store_indirect = true, .sampling = RSM_SAMPLING_FLUX,
                          .direct = {.shadow_size = 256, .pcf_radius = 1}};
}

// The image's random error sigma: per pixel and channel the spread over K random offsets, pooled relative to the mean
// (test_rsm_filter.c's random_error, with the flux samples' second offset drawn too).
static double random_error(rsm_testbed *t, const rsm_settings *s, int K)
{
    size_t npx = (size_t)s->width * s->height;
    double *s1 = calloc(npx * 3, sizeof(double)), *s2 = calloc(npx * 3, sizeof(double)), var = 0, mean = 0;
    size_t cnt = 0;
    rsm_frame f = {0};
    rsm_renderer rr;
    if (rsm_create(&ctx, &t->gs, s, &rr) != BN_OK) {
        CHECK(false, "rsm_create");
        free(s1), free(s2);
        return 0;
    }
    for (int k = 0; k < K; k++) {
        rr.settings.rotation_turns = (float)uniform01(), rr.settings.jitter_turns = (float)uniform01();
        if (k) rsm_frame_free(&f);
        if (rsm_frame_render(&ctx, &rr, &t->gs, &t->env, &t->cam, &f) != BN_OK) {
            CHECK(false, "frame %d", k);
            memset(&f, 0, sizeof f);
            break;
        }
        for (size_t i = 0; i < npx * 3; i++) {
            double v = f.indirect[4 * (i / 3) + i % 3];
            s1[i] += v, s2[i] += v * v;
        }
    }
    rsm_destroy(&ctx, &rr);
    for (size_t i = 0; f.indirect && i < npx * 3; i++) {
        if (!covered(&f, i / 3)) continue;
        double m = s1[i] / K;
        var += fmax(0, s2[i] / K - m * m) * K / (K - 1), mean += m, cnt++;
    }
    rsm_frame_free(&f);
    free(s1), free(s2);
    return cnt && mean > 0 ? sqrt(var / cnt) / (mean / cnt) : 0;
}

// test_rsm_filter.c's flicker bound in the new mode (the defaults with --sampling flux, F = 1 and 4): the spot turns by
// 0.25 degrees; the change on the static pixels is at most the exhaustive sum's change plus sqrt 2 times the image's
// random error sigma (two frames' random errors at most independent), plus 25 % for the map's re-rasterisation. The
// flux samples move with the map (drawn from it every frame): still one estimate of the new sum, as bounded.
static double flux_sigma(rsm_testbed *t, const rsm_settings *rs, const rsm_frame *a, void *arg)
{
    (void)a, (void)arg;
    return random_error(t, rs, 4);
}

static void test_flicker(rsm_testbed *t, scene *s)
{
    for (int F = 1; F <= 4; F += 3) {
        rsm_settings rs = flux_defaults(80, 45);
        rs.lowres = (uint32_t)F;
        if (!rsm_check_flicker(&ctx, t, s, &rs, flux_sigma, NULL, F == 1 ? "--sampling flux, F = 1" : "--sampling flux, F = 4")) break;
    }
}

// Grazing light (a sun 5 degrees over the floor; the wall's light comes from the floor, a band 15 texels tall in the
// map): the wall's error against the CPU reference, both samplings at the defaults (S 256, F 1, no filter: the
// estimator itself), 80x45. The flux technique puts its samples on that band wherever the pixel projects. Bound: the
// every-texel image's error (test_rsm.c: under 15 %) plus 2 sigma of the wall's random error, sigma measured here.
static void test_grazing(void)
{
    scene s;
    rsm_scene_grazing(&s, 5.0f);
    rsm_testbed t;
    CHECK(rsm_testbed_init(&t, &ctx, &s, 80, 45, 1, 0.06) == BN_OK);
    for (uint32_t sm = RSM_SAMPLING_PATTERN; sm <= RSM_SAMPLING_FLUX; sm++) {
        rsm_settings rs = flux_defaults(80, 45);
        rs.rsm_size = 256, rs.lowres = 1, rs.filter = RSM_FILTER_NONE, rs.sampling = sm;
        rsm_frame f;
        if (!rsm_test_render(&ctx, &t, &rs, &f)) break;
        rsm_error e;
        rsm_compare(&s, &t.rcv, t.E_ref, &f, 1.0, NULL, &e);
        double sigma = random_error(&t, &rs, 4);
        int r = RSM_REGION_WALLS;
        printf("grazing light, %s sampling: wall error %.3f (mean ratio %.3f), random error %.3f\n", sm == RSM_SAMPLING_FLUX ? "flux" : "pattern",
               e.rel_l1[r], e.gpu_mean[r] / e.ref_mean[r], sigma);
        CHECK(e.pixels[r] > 200);
        if (sm == RSM_SAMPLING_FLUX) CHECK(e.rel_l1[r] <= 0.15 + 2 * sigma, "%g (sigma %g)", e.rel_l1[r], sigma);
        rsm_frame_free(&f);
    }
    rsm_testbed_finish(&t, &ctx);
    scene_free(&s);
}

// With the argument "shared" (the ctest entry test_rsm_flux_shared): the near-ceiling check on the shared box with
// the built-in box's spot (rsm_scene_shared_cornell).
static int shared_part(void)
{
    const char *path = test_shared_or_skip("cornell/cornell_box.gltf");
    gpu_test_init(&ctx, false);
    scene s;
    bool loaded = rsm_scene_shared_cornell(path, &s) == BN_OK;
    CHECK(loaded, "load %s", path);
    rsm_testbed t;
    if (loaded && rsm_testbed_init(&t, &ctx, &s, 640, 360, 16, 0.06) == BN_OK) {
        test_near_ceiling(&t);
        rsm_testbed_finish(&t, &ctx);
    }
    if (loaded) scene_free(&s);
    gpu_test_finish(&ctx);
    return check_report();
}

int main(int argc, char **argv)
{
    if (test_shared_part(argc, argv)) return shared_part();
    gpu_test_init(&ctx, true);
    scene s;
    CHECK(scene_builtin("cornell", &s) == BN_OK);
    rsm_testbed t;
    // No CPU reference for the twin and the unbiasedness (stride = the width: one receiver; coarse cells).
    CHECK(rsm_testbed_init(&t, &ctx, &s, 48, 27, 48, 0.5) == BN_OK);
    for (size_t i = 0; i < 48 * 27; i++) t.rcv.surface[i] = -1;
    rsm_receivers full;
    CHECK(rsm_receivers_from_camera(&s, &t.bvh, &t.cam, &full) == BN_OK);
    memcpy(t.rcv.surface, full.surface, 48 * 27 * sizeof *full.surface); // every pixel's region (no reference needed)
    rsm_receivers_free(&full);
    test_twin(&t);
    test_unbiased(&t);
    rsm_testbed_finish(&t, &ctx);
    CHECK(rsm_testbed_init(&t, &ctx, &s, 80, 45, 80, 0.5) == BN_OK);
    test_flicker(&t, &s);
    rsm_testbed_finish(&t, &ctx);
    test_grazing();
    CHECK(rsm_testbed_init(&t, &ctx, &s, 640, 360, 16, 0.06) == BN_OK);
    printf("reference: %.1f s\n", t.ref_s);
    test_near_ceiling(&t);
    rsm_testbed_finish(&t, &ctx);
    scene_free(&s);
    gpu_test_finish(&ctx);
    return check_report();
}
