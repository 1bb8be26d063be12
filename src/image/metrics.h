// Error metrics between a test image and a reference image (plain C, no Vulkan): what `bounce diff` prints and
// what the benchmark harness records. Formulas, the mask rule and the heatmap colour map: docs/metrics.md.
//
// Notation: a = test image, b = reference, both linear RGBA float (image.h); only R, G, B are compared (alpha
// never is). P = the set of compared pixels (all, or those the mask selects), C = the compared channels
// (R, G, B for METRICS_RGB; the single luminance Y = 0.2126 R + 0.7152 G + 0.0722 B for METRICS_LUMINANCE),
// N = |P| |C| samples. NaN/Inf samples count as 0 (as image_load replaces them) and are counted.
#pragma once
#include <stdbool.h>
#include <stdint.h>

#include "core/json.h"
#include "image/image.h"

// The denominators' epsilons (same units as the images: renderer radiance). Fixed, so numbers from different
// runs compare; they are written into the JSON beside the metrics.
#define METRICS_REL_MSE_EPS 1e-2
#define METRICS_SMAPE_EPS 1e-2
// Linear Rec. 709 / sRGB-primaries luminance weights (ITU-R BT.709-6, item 3.2); they sum to 1.
#define METRICS_LUMA_R 0.2126
#define METRICS_LUMA_G 0.7152
#define METRICS_LUMA_B 0.0722

typedef enum metrics_channel { METRICS_RGB, METRICS_LUMINANCE } metrics_channel;
// "rgb", "luminance", NULL: indexable by metrics_channel, usable as an OPT_CHOICE list.
extern const char *const metrics_channel_names[];

// The metrics, each listed once: the struct member and its JSON key are the same name.
// X(name, description)
#define METRICS_NUMBERS(X)                                                                                          \
    X(rmse, "root mean squared error: sqrt(sum (a-b)^2 / N)")                                                      \
    X(rel_mse, "relative MSE: sum (a-b)^2 / (b^2 + METRICS_REL_MSE_EPS) / N")                                      \
    X(mae, "mean absolute error: sum |a-b| / N")                                                                   \
    X(smape, "symmetric relative error: sum 2|a-b| / (|a| + |b| + METRICS_SMAPE_EPS) / N, in [0, 2)")             \
    X(max_abs, "maximum of |a-b| over the compared samples")                                                       \
    X(psnr_tonemapped_db, "10 log10(255^2 / MSE of tonemap_pixel codes), +inf (JSON null) when the codes agree")
#define METRICS_COUNTS(X)                                                                                           \
    X(pixels, "compared pixels |P|")                                                                               \
    X(nonfinite_test, "NaN/Inf samples (any of R, G, B, A; whole image) in the test image, counted as 0")          \
    X(nonfinite_ref, "NaN/Inf samples in the reference, counted as 0")

// Where max_abs occurs: the first such sample in row-major order (then channel order). channel indexes C:
// 0..2 = R, G, B for METRICS_RGB, 0 = Y for METRICS_LUMINANCE (metrics_channel_label names it).
typedef struct metrics_pixel {
    uint32_t x, y;
    int channel;
} metrics_pixel;

typedef struct image_metrics {
#define METRICS_MEMBER_(name, doc) double name;
    METRICS_NUMBERS(METRICS_MEMBER_)
#undef METRICS_MEMBER_
#define METRICS_MEMBER_(name, doc) uint64_t name;
    METRICS_COUNTS(METRICS_MEMBER_)
#undef METRICS_MEMBER_
    metrics_pixel max_pixel;
    // The settings the numbers depend on (also written to JSON).
    metrics_channel channel;
    float exposure_ev;      // exposure of the tone mapping behind psnr_tonemapped_db
    uint32_t width, height; // image size
} image_metrics;

// A per-pixel selection: keep[y*width + x] != 0 means the pixel is compared.
typedef struct metrics_mask {
    uint32_t width, height;
    uint8_t *keep;
    uint64_t selected; // pixels with keep != 0
} metrics_mask;

// The mask rule: a pixel is selected when its mask value is > 0.5 (strictly; NaN is not), the value being the
// alpha channel when the mask file has one (use_alpha) and the first channel (R; Y for a luminance-only file)
// otherwise. `what` names the mask in the error line (out of memory).
bn_result metrics_mask_from_image(const image *img, bool use_alpha, metrics_mask *out, const char *what);
// Loads a mask file (EXR or .hdr, through image_load) and applies the rule with use_alpha = the file has an A
// channel. Load errors are logged by image_load (one line naming the file).
bn_result metrics_mask_load(const char *path, metrics_mask *out);
void metrics_mask_free(metrics_mask *m);

typedef struct metrics_options {
    metrics_channel channel;
    float exposure_ev; // tonemap_pixel's exposure for the PSNR
    // Names for error lines (file names in `bounce diff`); NULL gives "test image", "reference", "mask".
    const char *test_name, *ref_name, *mask_name;
} metrics_options;

// Computes every metric. `mask` may be NULL (all pixels). BN_EINPUT with one error line when the sizes differ
// (test vs reference, or mask vs images) or when no pixel is selected; BN_OK otherwise.
bn_result metrics_compute(const image *test, const image *ref, const metrics_mask *mask, const metrics_options *opt,
                          image_metrics *out);

// Relative RMS error of `test` against a Monte Carlo reference with the reference's noise removed. With v_i the
// variance of the reference's pixel mean (3 floats per pixel: path_tracer_read's layer) and d_i = test - ref per
// channel, E[d_i^2] = bias_i^2 + v_i, so e = sqrt(max(mean d^2 - mean v, 0)) / mean |ref|, over the RGB channels of
// the pixels with mask[i] != 0 (mask NULL: every pixel). The test image's own noise stays in (it is its error).
// *sigma (may be NULL) gets e's standard error: Var(d^2 - v) = 2 v^2 + 4 bias^2 v per value (d standing in for the
// bias), so mean d^2 - mean v has s = sqrt(sum (2 v^2 + 4 d^2 v)) / n and e about s / (2 e m^2) (sqrt(s) / m at e = 0).
// NAN when no pixel is selected or the reference is 0 there.
double metrics_rel_rms_denoised(const image *test, const image *ref, const float *ref_variance, const uint8_t *mask,
                                double *sigma);

// "R", "G", "B" (METRICS_RGB) or "Y" (METRICS_LUMINANCE) for max_pixel.channel.
const char *metrics_channel_label(metrics_channel ch, int channel);

// JSON: metrics_json writes one object (a value: after json_key, in an array, or top level);
// metrics_json_fields writes the same members into the object the caller has open. Keys: every name of
// METRICS_NUMBERS and METRICS_COUNTS, "max_pixel": {"x", "y", "channel": "R"|"G"|"B"|"Y"}, "channel":
// "rgb"|"luminance", "exposure_ev", "rel_mse_eps", "smape_eps", "width", "height". Non-finite numbers are null.
void metrics_json(json_writer *j, const image_metrics *m);
void metrics_json_fields(json_writer *j, const image_metrics *m);

// ---- error heatmap ------------------------------------------------------------------------------------------
// Per-pixel error e(x, y) = mean over C of |a-b| (so |Y_a - Y_b| for METRICS_LUMINANCE), NaN/Inf as 0.
// Fills err[y*width + x] for every pixel (masked-out ones too) and returns in *max_selected the largest e over the
// selected pixels. Sizes must match (as metrics_compute; BN_EINPUT with one line otherwise).
bn_result metrics_error_map(const image *test, const image *ref, const metrics_mask *mask, const metrics_options *opt,
                            float *err, double *max_selected);
// The viridis colour map (van der Walt, Smith & Firing 2015, matplotlib's default; CC0), 256 entries of 8-bit
// sRGB codes: t in [0, 1] (clamped; NaN -> 0) picks entry min(255, floor(256 t)), as matplotlib does.
void metrics_viridis(double t, uint8_t rgb[3]);
// Masked-out pixels in the heatmap: mid grey, a colour viridis never takes.
#define METRICS_HEATMAP_MASKED_GREY 128
// Writes the heatmap PNG (8-bit RGB): each selected pixel coloured viridis(e / scale); scale <= 0 means "the
// largest e over the selected pixels" (and t = 0 everywhere when that is 0). *scale_used (may be NULL) gets the
// scale applied. Through a temporary file renamed into place; an existing file is replaced only when `overwrite`.
bn_result metrics_heatmap_write(const char *path, const image *test, const image *ref, const metrics_mask *mask,
                                const metrics_options *opt, double scale, bool overwrite, double *scale_used);
