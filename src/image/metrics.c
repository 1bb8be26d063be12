// Error metrics (see metrics.h for the notation and docs/metrics.md for the formulas and their sources).
#include "image/metrics.h"

#include <errno.h>
#include <math.h>
#include <stb_image_write.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"

const char *const metrics_channel_names[] = {"rgb", "luminance", NULL};

const char *metrics_channel_label(metrics_channel ch, int channel)
{
    static const char *rgb[] = {"R", "G", "B"};
    if (ch == METRICS_LUMINANCE) return "Y";
    return channel >= 0 && channel < 3 ? rgb[channel] : "?";
}

// ---- masks --------------------------------------------------------------------------------------------------

bn_result metrics_mask_from_image(const image *img, bool use_alpha, metrics_mask *out, const char *what)
{
    memset(out, 0, sizeof *out);
    uint64_t n = (uint64_t)img->width * img->height;
    out->keep = bn_try_alloc(n ? n : 1, 1, what ? what : "mask");
    if (!out->keep) return BN_EFAIL;
    out->width = img->width, out->height = img->height;
    int c = use_alpha ? 3 : 0;
    for (uint64_t i = 0; i < n; i++) {
        float v = img->px[4 * i + c];
        out->keep[i] = v > 0.5f; // false for NaN
        out->selected += out->keep[i];
    }
    return BN_OK;
}

bn_result metrics_mask_load(const char *path, metrics_mask *out)
{
    memset(out, 0, sizeof *out);
    image img;
    image_load_info info;
    bn_result r = image_load(path, NULL, &img, &info);
    if (r) return r;
    r = metrics_mask_from_image(&img, info.had_alpha, out, path);
    image_free(&img);
    return r;
}

void metrics_mask_free(metrics_mask *m)
{
    free(m->keep);
    memset(m, 0, sizeof *m);
}

// ---- the metrics --------------------------------------------------------------------------------------------

static const char *name_or(const char *name, const char *fallback) { return name ? name : fallback; }

// Sizes agree (test, reference, mask) and something is selected; one error line otherwise.
static bn_result check_inputs(const image *a, const image *b, const metrics_mask *mask, const metrics_options *opt,
                              bool need_pixels)
{
    const char *na = name_or(opt->test_name, "test image"), *nb = name_or(opt->ref_name, "reference");
    const char *nm = name_or(opt->mask_name, "mask");
    if (a->width != b->width || a->height != b->height) {
        log_error("%s is %ux%u but %s is %ux%u: the images must have the same size", na, a->width, a->height, nb,
                  b->width, b->height);
        return BN_EINPUT;
    }
    if (a->width == 0 || a->height == 0 || !a->px || !b->px) {
        log_error("%s: empty image (%ux%u): nothing to compare", na, a->width, a->height);
        return BN_EINPUT;
    }
    if (mask && (mask->width != a->width || mask->height != a->height)) {
        log_error("%s is %ux%u but the images are %ux%u: the mask must have the same size", nm, mask->width,
                  mask->height, a->width, a->height);
        return BN_EINPUT;
    }
    if (need_pixels && mask && mask->selected == 0) {
        log_error("%s selects no pixels (a pixel is compared where the mask's alpha, or its first channel when it "
                  "has no alpha, is > 0.5)", nm);
        return BN_EINPUT;
    }
    return BN_OK;
}

static float finite_or_zero(float v) { return isfinite(v) ? v : 0.0f; }

// The compared values of one pixel (NaN/Inf as 0): 3 for RGB, 1 for luminance. Returns the count.
static int pixel_values(const float *p, metrics_channel ch, float v[3])
{
    float r = finite_or_zero(p[0]), g = finite_or_zero(p[1]), b = finite_or_zero(p[2]);
    if (ch == METRICS_LUMINANCE) {
        v[0] = (float)(METRICS_LUMA_R * r + METRICS_LUMA_G * g + METRICS_LUMA_B * b);
        return 1;
    }
    v[0] = r, v[1] = g, v[2] = b;
    return 3;
}

// 8-bit tone-mapped codes of the compared values (tonemap_pixel from image.h; luminance as grey (Y, Y, Y)).
static void pixel_codes(const float v[3], int nc, float exposure_ev, uint8_t code[3])
{
    float rgb[3] = {v[0], nc == 3 ? v[1] : v[0], nc == 3 ? v[2] : v[0]};
    tonemap_pixel(rgb, exposure_ev, code);
}

static uint64_t count_nonfinite(const image *img)
{
    uint64_t n = 0, count = (uint64_t)img->width * img->height * 4;
    for (uint64_t i = 0; i < count; i++) n += !isfinite(img->px[i]);
    return n;
}

bn_result metrics_compute(const image *test, const image *ref, const metrics_mask *mask, const metrics_options *opt,
                          image_metrics *out)
{
    memset(out, 0, sizeof *out);
    bn_result r = check_inputs(test, ref, mask, opt, true);
    if (r) return r;
    out->channel = opt->channel;
    out->exposure_ev = opt->exposure_ev;
    out->width = test->width, out->height = test->height;
    out->nonfinite_test = count_nonfinite(test);
    out->nonfinite_ref = count_nonfinite(ref);

    // Sums in double, per row first (each row's partial sums stay small next to the total, which bounds the
    // rounding error of the running total over up to 2^28 pixels).
    double sq = 0, rel = 0, ab = 0, sm = 0, code_sq = 0, max_abs = -1;
    uint64_t pixels = 0;
    int nc = 0;
    for (uint32_t y = 0; y < test->height; y++) {
        double rsq = 0, rrel = 0, rab = 0, rsm = 0, rcode = 0;
        for (uint32_t x = 0; x < test->width; x++) {
            if (mask && !mask->keep[(uint64_t)y * test->width + x]) continue;
            float va[3], vb[3];
            nc = pixel_values(image_at(test, x, y), opt->channel, va);
            pixel_values(image_at(ref, x, y), opt->channel, vb);
            for (int c = 0; c < nc; c++) {
                double a = va[c], b = vb[c], d = a - b, ad = fabs(d);
                rsq += d * d;
                rrel += d * d / (b * b + METRICS_REL_MSE_EPS);
                rab += ad;
                rsm += 2.0 * ad / (fabs(a) + fabs(b) + METRICS_SMAPE_EPS);
                if (ad > max_abs) {
                    max_abs = ad;
                    out->max_pixel = (metrics_pixel){x, y, c};
                }
            }
            uint8_t ca[3], cb[3];
            pixel_codes(va, nc, opt->exposure_ev, ca);
            pixel_codes(vb, nc, opt->exposure_ev, cb);
            for (int c = 0; c < nc; c++) {
                double d = (double)ca[c] - (double)cb[c];
                rcode += d * d;
            }
            pixels++;
        }
        sq += rsq, rel += rrel, ab += rab, sm += rsm, code_sq += rcode;
    }
    double n = (double)pixels * nc;
    out->pixels = pixels;
    out->rmse = sqrt(sq / n);
    out->rel_mse = rel / n;
    out->mae = ab / n;
    out->smape = sm / n;
    out->max_abs = max_abs;
    // PSNR = 10 log10(peak^2 / MSE) with peak 255 (8-bit codes); identical codes give +inf.
    double code_mse = code_sq / n;
    out->psnr_tonemapped_db = code_mse > 0 ? 10.0 * log10(255.0 * 255.0 / code_mse) : INFINITY;
    return BN_OK;
}

void metrics_json_fields(json_writer *j, const image_metrics *m)
{
#define METRICS_JSON_(name, doc) json_knumber(j, #name, m->name);
    METRICS_NUMBERS(METRICS_JSON_)
#undef METRICS_JSON_
#define METRICS_JSON_(name, doc) json_kint(j, #name, (int64_t)m->name);
    METRICS_COUNTS(METRICS_JSON_)
#undef METRICS_JSON_
    json_key(j, "max_pixel");
    json_object_begin(j);
    json_kint(j, "x", m->max_pixel.x);
    json_kint(j, "y", m->max_pixel.y);
    json_kstring(j, "channel", metrics_channel_label(m->channel, m->max_pixel.channel));
    json_object_end(j);
    json_kstring(j, "channel", metrics_channel_names[m->channel]);
    json_knumber(j, "exposure_ev", m->exposure_ev);
    json_knumber(j, "rel_mse_eps", METRICS_REL_MSE_EPS);
    json_knumber(j, "smape_eps", METRICS_SMAPE_EPS);
    json_kint(j, "width", m->width);
    json_kint(j, "height", m->height);
}

void metrics_json(json_writer *j, const image_metrics *m)
{
    json_object_begin(j);
    metrics_json_fields(j, m);
    json_object_end(j);
}

// ---- heatmap ------------------------------------------------------------------------------------------------

bn_result metrics_error_map(const image *test, const image *ref, const metrics_mask *mask, const metrics_options *opt,
                            float *err, double *max_selected)
{
    bn_result r = check_inputs(test, ref, mask, opt, false);
    if (r) return r;
    double mx = 0;
    for (uint32_t y = 0; y < test->height; y++)
        for (uint32_t x = 0; x < test->width; x++) {
            float va[3], vb[3];
            int nc = pixel_values(image_at(test, x, y), opt->channel, va);
            pixel_values(image_at(ref, x, y), opt->channel, vb);
            double e = 0;
            for (int c = 0; c < nc; c++) e += fabs((double)va[c] - (double)vb[c]);
            e /= nc;
            uint64_t i = (uint64_t)y * test->width + x;
            err[i] = (float)e;
            if ((!mask || mask->keep[i]) && e > mx) mx = e;
        }
    *max_selected = mx;
    return BN_OK;
}

// viridis by Stefan van der Walt, Nathaniel J. Smith and Eric Firing (2015; matplotlib's default colour map since
// 2.0, released under CC0): the published 256-entry table of sRGB values in [0, 1], each rounded to 8 bits.
static const uint8_t viridis_8bit[256][3] = {
    { 68,  1, 84}, { 68,  2, 86}, { 69,  4, 87}, { 69,  5, 89}, { 70,  7, 90}, { 70,  8, 92}, { 70, 10, 93}, { 70, 11, 94},
    { 71, 13, 96}, { 71, 14, 97}, { 71, 16, 99}, { 71, 17,100}, { 71, 19,101}, { 72, 20,103}, { 72, 22,104}, { 72, 23,105},
    { 72, 24,106}, { 72, 26,108}, { 72, 27,109}, { 72, 28,110}, { 72, 29,111}, { 72, 31,112}, { 72, 32,113}, { 72, 33,115},
    { 72, 35,116}, { 72, 36,117}, { 72, 37,118}, { 72, 38,119}, { 72, 40,120}, { 72, 41,121}, { 71, 42,122}, { 71, 44,122},
    { 71, 45,123}, { 71, 46,124}, { 71, 47,125}, { 70, 48,126}, { 70, 50,126}, { 70, 51,127}, { 70, 52,128}, { 69, 53,129},
    { 69, 55,129}, { 69, 56,130}, { 68, 57,131}, { 68, 58,131}, { 68, 59,132}, { 67, 61,132}, { 67, 62,133}, { 66, 63,133},
    { 66, 64,134}, { 66, 65,134}, { 65, 66,135}, { 65, 68,135}, { 64, 69,136}, { 64, 70,136}, { 63, 71,136}, { 63, 72,137},
    { 62, 73,137}, { 62, 74,137}, { 62, 76,138}, { 61, 77,138}, { 61, 78,138}, { 60, 79,138}, { 60, 80,139}, { 59, 81,139},
    { 59, 82,139}, { 58, 83,139}, { 58, 84,140}, { 57, 85,140}, { 57, 86,140}, { 56, 88,140}, { 56, 89,140}, { 55, 90,140},
    { 55, 91,141}, { 54, 92,141}, { 54, 93,141}, { 53, 94,141}, { 53, 95,141}, { 52, 96,141}, { 52, 97,141}, { 51, 98,141},
    { 51, 99,141}, { 50,100,142}, { 50,101,142}, { 49,102,142}, { 49,103,142}, { 49,104,142}, { 48,105,142}, { 48,106,142},
    { 47,107,142}, { 47,108,142}, { 46,109,142}, { 46,110,142}, { 46,111,142}, { 45,112,142}, { 45,113,142}, { 44,113,142},
    { 44,114,142}, { 44,115,142}, { 43,116,142}, { 43,117,142}, { 42,118,142}, { 42,119,142}, { 42,120,142}, { 41,121,142},
    { 41,122,142}, { 41,123,142}, { 40,124,142}, { 40,125,142}, { 39,126,142}, { 39,127,142}, { 39,128,142}, { 38,129,142},
    { 38,130,142}, { 38,130,142}, { 37,131,142}, { 37,132,142}, { 37,133,142}, { 36,134,142}, { 36,135,142}, { 35,136,142},
    { 35,137,142}, { 35,138,141}, { 34,139,141}, { 34,140,141}, { 34,141,141}, { 33,142,141}, { 33,143,141}, { 33,144,141},
    { 33,145,140}, { 32,146,140}, { 32,146,140}, { 32,147,140}, { 31,148,140}, { 31,149,139}, { 31,150,139}, { 31,151,139},
    { 31,152,139}, { 31,153,138}, { 31,154,138}, { 30,155,138}, { 30,156,137}, { 30,157,137}, { 31,158,137}, { 31,159,136},
    { 31,160,136}, { 31,161,136}, { 31,161,135}, { 31,162,135}, { 32,163,134}, { 32,164,134}, { 33,165,133}, { 33,166,133},
    { 34,167,133}, { 34,168,132}, { 35,169,131}, { 36,170,131}, { 37,171,130}, { 37,172,130}, { 38,173,129}, { 39,173,129},
    { 40,174,128}, { 41,175,127}, { 42,176,127}, { 44,177,126}, { 45,178,125}, { 46,179,124}, { 47,180,124}, { 49,181,123},
    { 50,182,122}, { 52,182,121}, { 53,183,121}, { 55,184,120}, { 56,185,119}, { 58,186,118}, { 59,187,117}, { 61,188,116},
    { 63,188,115}, { 64,189,114}, { 66,190,113}, { 68,191,112}, { 70,192,111}, { 72,193,110}, { 74,193,109}, { 76,194,108},
    { 78,195,107}, { 80,196,106}, { 82,197,105}, { 84,197,104}, { 86,198,103}, { 88,199,101}, { 90,200,100}, { 92,200, 99},
    { 94,201, 98}, { 96,202, 96}, { 99,203, 95}, {101,203, 94}, {103,204, 92}, {105,205, 91}, {108,205, 90}, {110,206, 88},
    {112,207, 87}, {115,208, 86}, {117,208, 84}, {119,209, 83}, {122,209, 81}, {124,210, 80}, {127,211, 78}, {129,211, 77},
    {132,212, 75}, {134,213, 73}, {137,213, 72}, {139,214, 70}, {142,214, 69}, {144,215, 67}, {147,215, 65}, {149,216, 64},
    {152,216, 62}, {155,217, 60}, {157,217, 59}, {160,218, 57}, {162,218, 55}, {165,219, 54}, {168,219, 52}, {170,220, 50},
    {173,220, 48}, {176,221, 47}, {178,221, 45}, {181,222, 43}, {184,222, 41}, {186,222, 40}, {189,223, 38}, {192,223, 37},
    {194,223, 35}, {197,224, 33}, {200,224, 32}, {202,225, 31}, {205,225, 29}, {208,225, 28}, {210,226, 27}, {213,226, 26},
    {216,226, 25}, {218,227, 25}, {221,227, 24}, {223,227, 24}, {226,228, 24}, {229,228, 25}, {231,228, 25}, {234,229, 26},
    {236,229, 27}, {239,229, 28}, {241,229, 29}, {244,230, 30}, {246,230, 32}, {248,230, 33}, {251,231, 35}, {253,231, 37},
};

void metrics_viridis(double t, uint8_t rgb[3])
{
    if (!(t > 0)) t = 0; // NaN too
    if (t > 1) t = 1;
    int i = (int)floor(256.0 * t);
    if (i > 255) i = 255;
    memcpy(rgb, viridis_8bit[i], 3);
}

static void png_write_cb(void *user, void *data, int size)
{
    if (size > 0) fwrite(data, 1, (size_t)size, user);
}

bn_result metrics_heatmap_write(const char *path, const image *test, const image *ref, const metrics_mask *mask,
                                const metrics_options *opt, double scale, bool overwrite, double *scale_used)
{
    bn_result r = check_inputs(test, ref, mask, opt, false);
    if (r) return r;
    if (!isfinite(scale)) {
        log_error("%s: heatmap scale %g is not finite", path, scale);
        return BN_EINPUT;
    }
    uint64_t n = (uint64_t)test->width * test->height;
    float *err = bn_try_alloc(n, sizeof *err, path);
    uint8_t *rgb8 = bn_try_alloc(n, 3, path);
    if (!err || !rgb8) {
        free(err), free(rgb8);
        return BN_EFAIL;
    }
    double mx;
    metrics_error_map(test, ref, mask, opt, err, &mx);
    double s = scale > 0 ? scale : mx;
    for (uint64_t i = 0; i < n; i++) {
        uint8_t *o = rgb8 + 3 * i;
        if (mask && !mask->keep[i]) o[0] = o[1] = o[2] = METRICS_HEATMAP_MASKED_GREY;
        else metrics_viridis(s > 0 ? err[i] / s : 0.0, o);
    }
    free(err);
    out_file o;
    if ((r = out_file_begin(&o, path, overwrite))) {
        free(rgb8);
        return r;
    }
    errno = 0;
    FILE *f = fopen(o.tmp_path, "wb");
    bool ok = f && stbi_write_png_to_func(png_write_cb, f, (int)test->width, (int)test->height, 3, rgb8,
                                          (int)test->width * 3) != 0;
    if (f) {
        ok = ok && !ferror(f);
        ok = (fclose(f) == 0) && ok;
    }
    free(rgb8);
    if (!ok) {
        log_error("%s: cannot write the heatmap PNG: %s", path, errno ? strerror(errno) : "encoder failed");
        out_file_abort(&o);
        return BN_EFAIL;
    }
    if ((r = out_file_commit(&o))) return r;
    if (scale_used) *scale_used = s;
    return BN_OK;
}

double metrics_rel_rms_denoised(const image *test, const image *ref, const float *ref_variance, const uint8_t *mask,
                                double *sigma)
{
    BN_CHECK(test->width == ref->width && test->height == ref->height);
    double se = 0, var = 0, s2 = 0, sum = 0;
    size_t n = 0;
    for (size_t i = 0; i < (size_t)ref->width * ref->height; i++) {
        if (mask && !mask[i]) continue;
        for (int c = 0; c < 3; c++) {
            double d = test->px[4 * i + c] - ref->px[4 * i + c], v = ref_variance[3 * i + c];
            se += d * d, var += v, s2 += 2 * v * v + 4 * d * d * v, sum += fabs(ref->px[4 * i + c]);
        }
        n += 3;
    }
    if (sigma) *sigma = NAN;
    if (!n || !(sum > 0)) return NAN;
    double m = sum / n, e = sqrt(fmax(0, (se - var) / n)) / m, sig_mse = sqrt(s2) / n;
    if (sigma) *sigma = e > 0 ? sig_mse / (2 * e * m * m) : sqrt(sig_mse) / m;
    return e;
}
