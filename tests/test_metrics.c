// Error metrics (image/metrics.h): every metric against closed forms on synthetic images (constant offset,
// single-pixel spike, masks, known 8-bit differences for the PSNR), symmetry, zero error for identical images,
// a brute-force reference on random images, NaN/Inf handling, the mask rule on EXR files, the JSON keys, the
// viridis table, and the heatmap PNG read back (colours, scale, no overwrite without asking).
#include <math.h>
#include <stb_image.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "check.h"
#include "core/json.h"
#include "core/util.h"
#include "image/metrics.h"

static char g_tmp[4096];

static const char *tmp_path(const char *name)
{
    static char buf[4][4200];
    static int slot;
    char *p = buf[slot++ % 4];
    snprintf(p, 4200, "%s/%s", g_tmp, name);
    return p;
}

#define TEST_RNG_SEED 0x2545f4914f6cdd1dull
#include "test_rng.h"

static image make(uint32_t w, uint32_t h, float r, float g, float b)
{
    image img;
    BN_CHECK(image_alloc(&img, w, h, "test") == BN_OK);
    for (uint32_t y = 0; y < h; y++)
        for (uint32_t x = 0; x < w; x++) {
            float *p = image_at(&img, x, y);
            p[0] = r, p[1] = g, p[2] = b, p[3] = 1;
        }
    return img;
}

static bn_result compute(const image *a, const image *b, const metrics_mask *mask, metrics_channel ch, float ev,
                         image_metrics *m)
{
    metrics_options o = {.channel = ch, .exposure_ev = ev};
    return metrics_compute(a, b, mask, &o, m);
}

static int code_of(float v, float ev)
{
    float rgb[3] = {v, v, v};
    uint8_t c[3];
    tonemap_pixel(rgb, ev, c);
    return c[0];
}

// ---- identical images, constant offset --------------------------------------------------------------------------

static void test_identical(void)
{
    image a = make(13, 7, 0, 0, 0);
    for (uint32_t i = 0; i < 13 * 7 * 4; i++) a.px[i] = (float)(urand() * 10 - 2);
    image_metrics m;
    CHECK(compute(&a, &a, NULL, METRICS_RGB, 0, &m) == BN_OK);
    CHECK(m.rmse == 0 && m.rel_mse == 0 && m.mae == 0 && m.smape == 0 && m.max_abs == 0);
    CHECK(isinf(m.psnr_tonemapped_db) && m.psnr_tonemapped_db > 0, "identical images: PSNR %g", m.psnr_tonemapped_db);
    CHECK(m.pixels == 13 * 7 && m.width == 13 && m.height == 7);
    CHECK(m.max_pixel.x == 0 && m.max_pixel.y == 0 && m.max_pixel.channel == 0, "zero error: max at the first sample");
    CHECK(m.nonfinite_test == 0 && m.nonfinite_ref == 0);
    CHECK(compute(&a, &a, NULL, METRICS_LUMINANCE, 0, &m) == BN_OK && m.rmse == 0 && m.max_abs == 0);
    image_free(&a);
}

static void test_constant_offset(void)
{
    // a = b + d everywhere, b = c: every sample has the same error, so every mean is that sample's value.
    const double c = 0.5, d = 0.25; // exact in float
    image a = make(16, 9, (float)(c + d), (float)(c + d), (float)(c + d)), b = make(16, 9, (float)c, (float)c, (float)c);
    image_metrics m;
    CHECK(compute(&a, &b, NULL, METRICS_RGB, 0, &m) == BN_OK);
    CHECK_NEAR(m.rmse, d, 1e-15);
    CHECK_NEAR(m.mae, d, 1e-15);
    CHECK_NEAR(m.max_abs, d, 1e-15);
    CHECK_REL(m.rel_mse, d * d / (c * c + METRICS_REL_MSE_EPS), 1e-14, 0);
    CHECK_REL(m.smape, 2 * d / ((c + d) + c + METRICS_SMAPE_EPS), 1e-14, 0);
    CHECK(m.pixels == 144);
    // PSNR: every sample differs by the same code difference k, so MSE = k^2.
    int k = code_of((float)(c + d), 0) - code_of((float)c, 0);
    CHECK(k > 0, "codes %d vs %d", code_of((float)(c + d), 0), code_of((float)c, 0));
    CHECK_NEAR(m.psnr_tonemapped_db, 20 * log10(255.0 / k), 1e-12);
    // Reversed roles: relative MSE divides by the other image's square; the rest is symmetric.
    image_metrics r;
    CHECK(compute(&b, &a, NULL, METRICS_RGB, 0, &r) == BN_OK);
    CHECK_REL(r.rel_mse, d * d / ((c + d) * (c + d) + METRICS_REL_MSE_EPS), 1e-14, 0);
    CHECK(r.rmse == m.rmse && r.mae == m.mae && r.smape == m.smape && r.psnr_tonemapped_db == m.psnr_tonemapped_db);
    // Luminance: the weights sum to 1, so a grey offset d is a luminance offset d.
    CHECK(compute(&a, &b, NULL, METRICS_LUMINANCE, 0, &m) == BN_OK);
    CHECK_NEAR(m.rmse, d, 1e-7);
    CHECK_NEAR(m.mae, d, 1e-7);
    CHECK_REL(m.rel_mse, d * d / (c * c + METRICS_REL_MSE_EPS), 1e-6, 0);
    CHECK(m.max_pixel.channel == 0 && !strcmp(metrics_channel_label(METRICS_LUMINANCE, 0), "Y"));
    // Negative values: sMAPE uses magnitudes. a = -0.25, b = 0.5: 2 * 0.75 / (0.25 + 0.5 + eps).
    image n = make(4, 4, -0.25f, -0.25f, -0.25f);
    image p = make(4, 4, 0.5f, 0.5f, 0.5f);
    CHECK(compute(&n, &p, NULL, METRICS_RGB, 0, &m) == BN_OK);
    CHECK_REL(m.smape, 1.5 / (0.75 + METRICS_SMAPE_EPS), 1e-14, 0);
    CHECK_NEAR(m.max_abs, 0.75, 1e-15);
    image_free(&a), image_free(&b), image_free(&n), image_free(&p);
}

// ---- a single-pixel spike and masks -------------------------------------------------------------------------------

enum { SW = 8, SH = 6, SX = 5, SY = 2 };
static const double S = 3.0;

static void test_spike(void)
{
    image a = make(SW, SH, 0, 0, 0), b = make(SW, SH, 0, 0, 0);
    image_at(&a, SX, SY)[1] = (float)S; // G of pixel (5, 2)
    const double n = SW * SH * 3.0;
    image_metrics m, r;
    CHECK(compute(&a, &b, NULL, METRICS_RGB, 0, &m) == BN_OK);
    CHECK_REL(m.rmse, S / sqrt(n), 1e-15, 0);
    CHECK_REL(m.mae, S / n, 1e-15, 0);
    CHECK(m.max_abs == S && m.max_pixel.x == SX && m.max_pixel.y == SY && m.max_pixel.channel == 1,
          "max %g at (%u, %u, %d)", m.max_abs, m.max_pixel.x, m.max_pixel.y, m.max_pixel.channel);
    CHECK(!strcmp(metrics_channel_label(METRICS_RGB, m.max_pixel.channel), "G"));
    CHECK_REL(m.rel_mse, S * S / METRICS_REL_MSE_EPS / n, 1e-14, 0);
    CHECK_REL(m.smape, 2 * S / (S + METRICS_SMAPE_EPS) / n, 1e-14, 0);
    int k = code_of((float)S, 0); // code of 0 is 0
    CHECK(code_of(0, 0) == 0 && k > 0);
    CHECK_NEAR(m.psnr_tonemapped_db, 10 * log10(255.0 * 255.0 * n / (k * k)), 1e-12);
    // Swapped: the spike is now in the reference.
    CHECK(compute(&b, &a, NULL, METRICS_RGB, 0, &r) == BN_OK);
    CHECK_REL(r.rel_mse, S * S / (S * S + METRICS_REL_MSE_EPS) / n, 1e-14, 0);
    CHECK(r.rmse == m.rmse && r.mae == m.mae && r.smape == m.smape && r.max_abs == m.max_abs &&
          r.psnr_tonemapped_db == m.psnr_tonemapped_db);
    CHECK(r.max_pixel.x == SX && r.max_pixel.y == SY && r.max_pixel.channel == 1);
    // Luminance: the spike is 0.7152 S in Y, in one sample of SW*SH.
    CHECK(compute(&a, &b, NULL, METRICS_LUMINANCE, 0, &m) == BN_OK);
    double dy = METRICS_LUMA_G * S;
    CHECK_REL(m.rmse, dy / sqrt(SW * SH), 1e-7, 0);
    CHECK_REL(m.max_abs, dy, 1e-7, 0);
    CHECK(m.max_pixel.x == SX && m.max_pixel.y == SY && m.max_pixel.channel == 0);

    // A mask that removes the spike: no error left, one pixel fewer.
    image mimg = make(SW, SH, 1, 1, 1);
    image_at(&mimg, SX, SY)[0] = 0;
    metrics_mask mask;
    CHECK(metrics_mask_from_image(&mimg, false, &mask, "mask") == BN_OK && mask.selected == SW * SH - 1);
    CHECK(compute(&a, &b, &mask, METRICS_RGB, 0, &m) == BN_OK);
    CHECK(m.pixels == SW * SH - 1 && m.rmse == 0 && m.mae == 0 && m.max_abs == 0 && isinf(m.psnr_tonemapped_db));
    CHECK(!(m.max_pixel.x == SX && m.max_pixel.y == SY), "the masked-out pixel is never the max pixel");
    metrics_mask_free(&mask);
    // A mask that keeps only the spike's pixel: one pixel, 3 samples.
    for (uint32_t i = 0; i < SW * SH; i++) mimg.px[4 * i] = 0.25f;
    image_at(&mimg, SX, SY)[0] = 0.75f;
    CHECK(metrics_mask_from_image(&mimg, false, &mask, "mask") == BN_OK && mask.selected == 1);
    CHECK(compute(&a, &b, &mask, METRICS_RGB, 0, &m) == BN_OK);
    CHECK(m.pixels == 1);
    CHECK_REL(m.rmse, S / sqrt(3.0), 1e-15, 0);
    CHECK_REL(m.mae, S / 3, 1e-15, 0);
    CHECK_NEAR(m.psnr_tonemapped_db, 10 * log10(255.0 * 255.0 * 3 / (k * k)), 1e-12);
    metrics_mask_free(&mask);
    image_free(&mimg), image_free(&a), image_free(&b);
}

// The mask rule: value > 0.5 strictly, alpha when asked (the file has one), else the first channel; NaN is out.
static void test_mask_rule(void)
{
    image img = make(4, 1, 0, 0, 0);
    float vals[4][4] = {{0.5f, 1, 1, 0.51f}, {0.51f, 0, 0, 0.5f}, {NAN, 1, 1, NAN}, {2, 0, 0, 1}};
    memcpy(img.px, vals, sizeof vals);
    metrics_mask m;
    CHECK(metrics_mask_from_image(&img, false, &m, "m") == BN_OK);
    CHECK(m.selected == 2 && !m.keep[0] && m.keep[1] && !m.keep[2] && m.keep[3]);
    metrics_mask_free(&m);
    CHECK(metrics_mask_from_image(&img, true, &m, "m") == BN_OK);
    CHECK(m.selected == 2 && m.keep[0] && !m.keep[1] && !m.keep[2] && m.keep[3]);
    metrics_mask_free(&m);
    image_free(&img);

    // From files: Y only, RGB without alpha (first channel), RGBA (alpha wins over R).
    enum { W = 6, H = 3 };
    float y1[W * H], rgb[W * H * 3], rgba[W * H * 4];
    for (int i = 0; i < W * H; i++) {
        y1[i] = (i % 2) ? 1.0f : 0.0f;                                   // odd pixels
        rgb[3 * i] = (i % 3 == 0) ? 0.9f : 0.1f, rgb[3 * i + 1] = rgb[3 * i + 2] = 1; // every third
        rgba[4 * i] = 1, rgba[4 * i + 1] = rgba[4 * i + 2] = 1, rgba[4 * i + 3] = (i < 4) ? 1.0f : 0.0f; // first four
    }
    exr_layer ly = {"", 1, y1}, lr = {"", 3, rgb}, la = {"", 4, rgba};
    CHECK(exr_write_layers(tmp_path("mask_y.exr"), W, H, &ly, 1, IMAGE_PIXEL_HALF, true) == BN_OK);
    CHECK(exr_write_layers(tmp_path("mask_rgb.exr"), W, H, &lr, 1, IMAGE_PIXEL_FLOAT, true) == BN_OK);
    CHECK(exr_write_layers(tmp_path("mask_rgba.exr"), W, H, &la, 1, IMAGE_PIXEL_FLOAT, true) == BN_OK);
    CHECK(metrics_mask_load(tmp_path("mask_y.exr"), &m) == BN_OK && m.selected == W * H / 2 && m.keep[1] && !m.keep[0]);
    metrics_mask_free(&m);
    CHECK(metrics_mask_load(tmp_path("mask_rgb.exr"), &m) == BN_OK && m.selected == W * H / 3 && m.keep[3] && !m.keep[4]);
    metrics_mask_free(&m);
    CHECK(metrics_mask_load(tmp_path("mask_rgba.exr"), &m) == BN_OK && m.selected == 4 && m.keep[3] && !m.keep[4]);
    metrics_mask_free(&m);
    int before = log_error_count();
    CHECK(metrics_mask_load(tmp_path("no_such_mask.exr"), &m) == BN_EINPUT && log_error_count() == before + 1);
    metrics_mask_free(&m);
}

// ---- PSNR of known 8-bit differences, exposure ---------------------------------------------------------------------

// The smallest float in [lo, hi] whose tone-mapped code is `code` (bisection on the monotone tone curve).
static float value_for_code(int code, float ev)
{
    double lo = 0, hi = 64;
    for (int i = 0; i < 200; i++) {
        double mid = 0.5 * (lo + hi);
        if (code_of((float)mid, ev) >= code) hi = mid;
        else lo = mid;
    }
    return (float)hi;
}

static void test_psnr(void)
{
    // N pixels, K of them black in A and white (code 255, any value >= 7.24 saturates) in B in all three channels:
    // MSE = 255^2 K/N, PSNR = 10 log10(N/K). Here N = 100, K = 1: exactly 20 dB.
    image a = make(10, 10, 0, 0, 0), b = make(10, 10, 0, 0, 0);
    float *p = image_at(&b, 3, 7);
    p[0] = p[1] = p[2] = 100;
    image_metrics m;
    CHECK(compute(&a, &b, NULL, METRICS_RGB, 0, &m) == BN_OK);
    CHECK(code_of(100, 0) == 255);
    CHECK_NEAR(m.psnr_tonemapped_db, 20.0, 1e-12);
    // A known difference of D codes in one sample: PSNR = 10 log10(255^2 * 3N / D^2).
    const int base = 100, D = 7;
    float v0 = value_for_code(base, 0), v1 = value_for_code(base + D, 0);
    CHECK(code_of(v0, 0) == base && code_of(v1, 0) == base + D);
    image c = make(10, 10, v0, v0, v0), e = make(10, 10, v0, v0, v0);
    image_at(&e, 9, 9)[2] = v1;
    CHECK(compute(&c, &e, NULL, METRICS_RGB, 0, &m) == BN_OK);
    CHECK_NEAR(m.psnr_tonemapped_db, 10 * log10(255.0 * 255.0 * 300 / (D * D)), 1e-12);
    // Exposure: metrics at EV 1 of (a, b) are those at EV 0 of (2a, 2b) (powers of two scale exactly).
    image_metrics m1, m0;
    for (uint32_t i = 0; i < 100 * 4; i++) c.px[i] = (float)urand(), e.px[i] = (float)urand();
    image c2 = make(10, 10, 0, 0, 0), e2 = make(10, 10, 0, 0, 0);
    for (uint32_t i = 0; i < 100 * 4; i++) c2.px[i] = 2 * c.px[i], e2.px[i] = 2 * e.px[i];
    CHECK(compute(&c, &e, NULL, METRICS_RGB, 1, &m1) == BN_OK && compute(&c2, &e2, NULL, METRICS_RGB, 0, &m0) == BN_OK);
    CHECK(m1.psnr_tonemapped_db == m0.psnr_tonemapped_db, "%.17g vs %.17g", m1.psnr_tonemapped_db, m0.psnr_tonemapped_db);
    CHECK(m1.exposure_ev == 1 && isfinite(m1.psnr_tonemapped_db));
    CHECK(m0.rmse == 2 * m1.rmse && m0.mae == 2 * m1.mae && m0.max_abs == 2 * m1.max_abs, "linear metrics scale with the image");
    // Luminance PSNR: grey pixels tone-map to one code per pixel, so the 1-in-100 black/white pixel gives 20 dB too.
    CHECK(compute(&a, &b, NULL, METRICS_LUMINANCE, 0, &m) == BN_OK);
    CHECK_NEAR(m.psnr_tonemapped_db, 20.0, 1e-12);
    image_free(&a), image_free(&b), image_free(&c), image_free(&e), image_free(&c2), image_free(&e2);
}

// ---- random images against a brute-force reference; symmetry ---------------------------------------------------

static void test_random(void)
{
    enum { W = 37, H = 23 };
    image a = make(W, H, 0, 0, 0), b = make(W, H, 0, 0, 0), mimg = make(W, H, 0, 0, 0);
    for (uint32_t i = 0; i < W * H * 4; i++) {
        a.px[i] = (float)(urand() * 4 - 1);
        b.px[i] = (float)(urand() * 4 - 1);
        mimg.px[i] = (float)urand();
    }
    metrics_mask mask;
    CHECK(metrics_mask_from_image(&mimg, true, &mask, "mask") == BN_OK);
    // Brute force: flat loops over the masked samples, written from the formulas in docs/metrics.md.
    double sq = 0, rel = 0, ab = 0, sm = 0, mx = -1, cs = 0;
    uint64_t np = 0;
    for (uint32_t i = 0; i < W * H; i++) {
        if (!(mimg.px[4 * i + 3] > 0.5f)) continue;
        np++;
        uint8_t ca[3], cb[3];
        tonemap_pixel(a.px + 4 * i, 0.5f, ca);
        tonemap_pixel(b.px + 4 * i, 0.5f, cb);
        for (int c = 0; c < 3; c++) {
            double x = a.px[4 * i + c], y = b.px[4 * i + c], d = x - y;
            sq += d * d, rel += d * d / (y * y + 0.01), ab += fabs(d), sm += 2 * fabs(d) / (fabs(x) + fabs(y) + 0.01);
            mx = fmax(mx, fabs(d));
            cs += (double)(ca[c] - cb[c]) * (ca[c] - cb[c]);
        }
    }
    double n = 3.0 * np;
    image_metrics m, r;
    CHECK(compute(&a, &b, &mask, METRICS_RGB, 0.5f, &m) == BN_OK);
    CHECK(m.pixels == np && np == mask.selected && np > 0);
    CHECK_REL(m.rmse, sqrt(sq / n), 1e-12, 0);
    CHECK_REL(m.rel_mse, rel / n, 1e-12, 0);
    CHECK_REL(m.mae, ab / n, 1e-12, 0);
    CHECK_REL(m.smape, sm / n, 1e-12, 0);
    CHECK(m.max_abs == mx);
    CHECK_NEAR(m.psnr_tonemapped_db, 10 * log10(65025.0 * n / cs), 1e-10);
    const float *pa = image_at(&a, m.max_pixel.x, m.max_pixel.y), *pb = image_at(&b, m.max_pixel.x, m.max_pixel.y);
    CHECK(fabs((double)pa[m.max_pixel.channel] - pb[m.max_pixel.channel]) == mx, "max_pixel points at the max");
    // Symmetric metrics are exactly symmetric (the same sums in the same order); relative MSE is not.
    CHECK(compute(&b, &a, &mask, METRICS_RGB, 0.5f, &r) == BN_OK);
    CHECK(r.rmse == m.rmse && r.mae == m.mae && r.smape == m.smape && r.max_abs == m.max_abs &&
          r.psnr_tonemapped_db == m.psnr_tonemapped_db && r.pixels == m.pixels);
    CHECK(r.max_pixel.x == m.max_pixel.x && r.max_pixel.y == m.max_pixel.y && r.max_pixel.channel == m.max_pixel.channel);
    CHECK(r.rel_mse != m.rel_mse);
    // Bounds: sMAPE < 2, RMSE >= MAE (Jensen), max >= RMSE.
    CHECK(m.smape >= 0 && m.smape < 2 && m.rmse >= m.mae && m.max_abs >= m.rmse);
    metrics_mask_free(&mask);
    image_free(&a), image_free(&b), image_free(&mimg);
}

// ---- NaN/Inf, sizes -------------------------------------------------------------------------------------------

static void test_nonfinite_and_errors(void)
{
    image a = make(5, 4, 0.3f, 0.2f, 0.1f), b = make(5, 4, 0.3f, 0.2f, 0.1f), z = make(5, 4, 0.3f, 0.2f, 0.1f);
    image_at(&a, 1, 1)[0] = NAN;
    image_at(&a, 2, 3)[2] = INFINITY;
    image_at(&a, 4, 0)[3] = -INFINITY; // alpha: counted, never compared
    image_at(&z, 1, 1)[0] = 0;
    image_at(&z, 2, 3)[2] = 0;
    image_at(&b, 0, 0)[1] = NAN;
    image_metrics m, mz;
    CHECK(compute(&a, &b, NULL, METRICS_RGB, 0, &m) == BN_OK);
    CHECK(m.nonfinite_test == 3 && m.nonfinite_ref == 1, "%llu %llu", (unsigned long long)m.nonfinite_test,
          (unsigned long long)m.nonfinite_ref);
    CHECK(isfinite(m.rmse) && isfinite(m.rel_mse) && isfinite(m.smape) && isfinite(m.psnr_tonemapped_db));
    image_at(&b, 0, 0)[1] = 0;
    CHECK(compute(&z, &b, NULL, METRICS_RGB, 0, &mz) == BN_OK);
    CHECK(m.rmse == mz.rmse && m.rel_mse == mz.rel_mse && m.mae == mz.mae && m.smape == mz.smape &&
          m.max_abs == mz.max_abs && m.psnr_tonemapped_db == mz.psnr_tonemapped_db, "NaN/Inf compare as 0");
    CHECK(m.max_abs == 0.3f && m.max_pixel.x == 1 && m.max_pixel.y == 1 && m.max_pixel.channel == 0);

    // Sizes: one error line each, BN_EINPUT.
    image c = make(5, 3, 0, 0, 0);
    int before = log_error_count();
    metrics_options o = {.test_name = "a.exr", .ref_name = "b.exr", .mask_name = "m.exr"};
    CHECK(metrics_compute(&a, &c, NULL, &o, &m) == BN_EINPUT && log_error_count() == before + 1);
    metrics_mask mask;
    CHECK(metrics_mask_from_image(&c, false, &mask, "m") == BN_OK && mask.selected == 0);
    before = log_error_count();
    CHECK(metrics_compute(&a, &b, &mask, &o, &m) == BN_EINPUT && log_error_count() == before + 1, "mask size");
    metrics_mask_free(&mask);
    image d = make(5, 4, 0, 0, 0);
    CHECK(metrics_mask_from_image(&d, false, &mask, "m") == BN_OK && mask.selected == 0);
    before = log_error_count();
    CHECK(metrics_compute(&a, &b, &mask, &o, &m) == BN_EINPUT && log_error_count() == before + 1, "empty mask");
    float err[20];
    double mx;
    CHECK(metrics_error_map(&a, &b, &mask, &o, err, &mx) == BN_OK && mx == 0, "empty mask: an all-grey heatmap is fine");
    metrics_mask_free(&mask);
    image_free(&a), image_free(&b), image_free(&z), image_free(&c), image_free(&d);
}

// ---- JSON -----------------------------------------------------------------------------------------------------

static void test_json(void)
{
    image a = make(SW, SH, 0, 0, 0), b = make(SW, SH, 0, 0, 0);
    image_at(&a, SX, SY)[1] = (float)S;
    image_metrics m;
    CHECK(compute(&a, &b, NULL, METRICS_RGB, 0, &m) == BN_OK);
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    json_writer j;
    json_begin(&j, f, false);
    json_array_begin(&j);
    metrics_json(&j, &m);
    CHECK(compute(&a, &a, NULL, METRICS_LUMINANCE, 2, &m) == BN_OK);
    metrics_json(&j, &m);
    json_array_end(&j);
    json_end(&j);
    fclose(f);
    static const char *want[] = {
        "[{\"rmse\":0.25,", "\"rel_mse\":6.25,", "\"max_abs\":3,", "\"pixels\":48,", "\"nonfinite_test\":0,",
        "\"nonfinite_ref\":0,", "\"max_pixel\":{\"x\":5,\"y\":2,\"channel\":\"G\"}", "\"channel\":\"rgb\"",
        "\"exposure_ev\":0,", "\"rel_mse_eps\":0.01,", "\"smape_eps\":0.01,", "\"width\":8,", "\"height\":6}",
        // the second object: identical images, PSNR +inf -> null
        "\"psnr_tonemapped_db\":null", "\"channel\":\"Y\"}", "\"channel\":\"luminance\"", "\"exposure_ev\":2,",
    };
    for (size_t i = 0; i < sizeof want / sizeof *want; i++) CHECK(strstr(buf, want[i]) != NULL, "JSON lacks %s: %s", want[i], buf);
    // Every key of the X-macro lists, once per object.
#define KEY_(name, doc) "\"" #name "\":",
    static const char *keys[] = {METRICS_NUMBERS(KEY_) METRICS_COUNTS(KEY_)};
#undef KEY_
    for (size_t i = 0; i < sizeof keys / sizeof *keys; i++) {
        int n = 0;
        for (const char *p = buf; (p = strstr(p, keys[i])); p++) n++;
        CHECK(n == 2, "%s appears %d times", keys[i], n);
    }
    CHECK(!strstr(buf, "\"smape\":null") && !strstr(buf, ":nan") && !strstr(buf, ":inf") && !strstr(buf, ":-"), "%s", buf);
    free(buf);
    image_free(&a), image_free(&b);
}

// ---- viridis and the heatmap ----------------------------------------------------------------------------------

static void test_heatmap(void)
{
    uint8_t c[3];
    // Published end points and middle entry (index 128) of viridis, as 8-bit codes.
    metrics_viridis(0, c);
    CHECK(c[0] == 68 && c[1] == 1 && c[2] == 84, "viridis(0) = %d %d %d", c[0], c[1], c[2]);
    metrics_viridis(1, c);
    CHECK(c[0] == 253 && c[1] == 231 && c[2] == 37, "viridis(1) = %d %d %d", c[0], c[1], c[2]);
    metrics_viridis(0.5, c);
    CHECK(c[0] == 33 && c[1] == 145 && c[2] == 140, "viridis(0.5) = %d %d %d", c[0], c[1], c[2]);
    uint8_t lo[3], hi[3];
    metrics_viridis(-3, lo), metrics_viridis(NAN, c), metrics_viridis(7, hi);
    static const uint8_t first[3] = {68, 1, 84}, last[3] = {253, 231, 37};
    CHECK(!memcmp(lo, first, 3) && !memcmp(c, lo, 3) && !memcmp(hi, last, 3), "clamped outside [0, 1], NaN -> 0");
    // Monotone lightness: viridis's luma (Rec. 601 weights on the codes) rises from end to end.
    double prev = -1;
    bool rising = true;
    for (int i = 0; i < 256; i++) {
        metrics_viridis((i + 0.5) / 256, c);
        double l = 0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2];
        rising = rising && l >= prev - 0.5; // 8-bit rounding may tie or dip by < 1 code
        prev = l;
    }
    CHECK(rising, "viridis luma is monotone");
    // None of its entries is the masked-out grey.
    bool grey = false;
    for (int i = 0; i < 256; i++) {
        metrics_viridis(i / 255.0, c);
        grey = grey || (c[0] == c[1] && c[1] == c[2]);
    }
    CHECK(!grey);

    // The error map: spike S in G -> S/3 at its pixel (mean over three channels), 0 elsewhere.
    image a = make(SW, SH, 0, 0, 0), b = make(SW, SH, 0, 0, 0);
    image_at(&a, SX, SY)[1] = (float)S;
    image_at(&a, 0, 0)[0] = 0.5f; // a second, smaller error: 0.5/3
    float err[SW * SH];
    double mx;
    metrics_options o = {.channel = METRICS_RGB};
    CHECK(metrics_error_map(&a, &b, NULL, &o, err, &mx) == BN_OK);
    CHECK_NEAR(mx, S / 3, 1e-7);
    CHECK_NEAR(err[SY * SW + SX], S / 3, 1e-7);
    CHECK_NEAR(err[0], 0.5 / 3, 1e-7);
    CHECK(err[1] == 0);
    o.channel = METRICS_LUMINANCE;
    CHECK(metrics_error_map(&a, &b, NULL, &o, err, &mx) == BN_OK);
    CHECK_NEAR(err[SY * SW + SX], METRICS_LUMA_G * S, 1e-6);
    o.channel = METRICS_RGB;

    // The PNG: auto scale (top colour at the spike), mask grey, explicit scale, no overwrite unasked.
    image mimg = make(SW, SH, 1, 1, 1);
    image_at(&mimg, 1, 0)[0] = 0;
    metrics_mask mask;
    CHECK(metrics_mask_from_image(&mimg, false, &mask, "mask") == BN_OK);
    const char *png = tmp_path("heat.png");
    unlink(png);
    double used = 0;
    CHECK(metrics_heatmap_write(png, &a, &b, &mask, &o, 0, false, &used) == BN_OK);
    CHECK_NEAR(used, S / 3, 1e-7);
    int w, h, n;
    uint8_t *px = stbi_load(png, &w, &h, &n, 3);
    CHECK(px && w == SW && h == SH);
    if (px) {
        metrics_viridis(1, hi);
        metrics_viridis(0, lo);
        uint8_t mid[3];
        metrics_viridis(0.5 / S, mid); // 0.5/3 over S/3
        CHECK(!memcmp(px + 3 * (SY * SW + SX), hi, 3), "spike = top colour");
        CHECK(!memcmp(px + 3 * 0, mid, 3), "pixel (0,0) = viridis(1/6)");
        CHECK(px[3] == 128 && px[4] == 128 && px[5] == 128, "masked pixel grey");
        CHECK(!memcmp(px + 3 * 2, lo, 3), "no error = bottom colour");
        stbi_image_free(px);
    }
    struct stat st0, st1;
    stat(png, &st0);
    int before = log_error_count();
    CHECK(metrics_heatmap_write(png, &a, &b, NULL, &o, 0, false, NULL) == BN_EINPUT && log_error_count() == before + 1,
          "an existing heatmap is not replaced without overwrite");
    stat(png, &st1);
    CHECK(st0.st_size == st1.st_size && st0.st_mtime == st1.st_mtime);
    // Explicit scale 2S/3: the spike sits at t = 0.5.
    CHECK(metrics_heatmap_write(png, &a, &b, NULL, &o, 2 * S / 3, true, &used) == BN_OK && used == 2 * S / 3);
    px = stbi_load(png, &w, &h, &n, 3);
    CHECK(px != NULL);
    if (px) {
        metrics_viridis(0.5, c);
        CHECK(!memcmp(px + 3 * (SY * SW + SX), c, 3));
        CHECK(!memcmp(px + 3, lo, 3), "no mask: pixel (1,0) coloured, not grey");
        stbi_image_free(px);
    }
    // Identical images: scale 0, everything the bottom colour.
    CHECK(metrics_heatmap_write(png, &b, &b, NULL, &o, 0, true, &used) == BN_OK && used == 0);
    px = stbi_load(png, &w, &h, &n, 3);
    bool all_lo = px != NULL;
    for (int i = 0; px && i < SW * SH; i++) all_lo = all_lo && !memcmp(px + 3 * i, lo, 3);
    CHECK(all_lo);
    stbi_image_free(px);
    // Size mismatch: one line, no file.
    image c2 = make(3, 3, 0, 0, 0);
    const char *png2 = tmp_path("heat2.png");
    unlink(png2);
    before = log_error_count();
    CHECK(metrics_heatmap_write(png2, &a, &c2, NULL, &o, 0, false, NULL) == BN_EINPUT && log_error_count() == before + 1);
    CHECK(!file_exists(png2));
    metrics_mask_free(&mask);
    image_free(&a), image_free(&b), image_free(&mimg), image_free(&c2);
}

// metrics_rel_rms_denoised against hand values: reference 2 everywhere with variance 0.01 per value; a test off by 0.1
// (d^2 = var) has no bias left; off by 0.2, sqrt(0.04 - 0.01) / 2; the mask picks the left half only; the standard
// error follows sqrt(sum (2 v^2 + 4 d^2 v)) / n / (2 e m^2).
static void test_denoised(void)
{
    image ref, a;
    CHECK(image_alloc(&ref, 8, 4, "ref") == BN_OK && image_alloc(&a, 8, 4, "a") == BN_OK);
    float var[8 * 4 * 3];
    uint8_t mask[8 * 4];
    for (int i = 0; i < 32; i++) {
        for (int c = 0; c < 4; c++) ref.px[4 * i + c] = 2, a.px[4 * i + c] = (i % 8 < 4) ? 2.1f : 2.2f;
        for (int c = 0; c < 3; c++) var[3 * i + c] = 0.01f;
        mask[i] = i % 8 < 4;
    }
    double sigma;
    CHECK_NEAR(metrics_rel_rms_denoised(&a, &ref, var, mask, &sigma), 0, 1e-3); // float rounding of 2.1 - 2 and 0.01
    for (int i = 0; i < 32; i++) mask[i] = !mask[i];
    double e = metrics_rel_rms_denoised(&a, &ref, var, mask, &sigma);
    CHECK_NEAR(e, sqrt(0.03) / 2, 1e-5);
    double n = 48, s = sqrt(n * (2 * 1e-4 + 4 * 0.04 * 0.01)) / n;
    CHECK_NEAR(sigma, s / (2 * e * 4), 1e-5);
    CHECK(isnan(metrics_rel_rms_denoised(&a, &ref, var, (uint8_t[32]){0}, NULL)), "no pixel selected gives NaN");
    image_free(&ref), image_free(&a);
}

int main(void)
{
    snprintf(g_tmp, sizeof g_tmp, "%s/test_metrics", BOUNCE_TEST_TMP);
    mkdir(BOUNCE_TEST_TMP, 0755);
    mkdir(g_tmp, 0755);
    test_identical();
    test_constant_offset();
    test_spike();
    test_mask_rule();
    test_psnr();
    test_random();
    test_nonfinite_and_errors();
    test_json();
    test_heatmap();
    test_denoised();
    return check_report();
}
