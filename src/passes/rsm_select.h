// The RSM sample count for a target error (render --method rsm --target-error E; docs/model-selection.md "RSM").
//
// The error is the clean-image metric of docs/rsm.md: the relative RMS error of the indirect layer against the
// converged indirect of the same RSM (every texel, F = 1), over the R, G, B samples of the covered pixels. With the
// pattern turned by a global random rotation u (rotation_turns; interleaving keeps each cell's rotation uniform), the
// gathered irradiance of every cell is an unbiased estimate of the r_max-truncated sum (docs/rsm.md "The pattern"),
// so at sample i of an image with N samples per pixel and light
//
//   E_u[(x_i - c_i)^2] = b_i^2 + v_i(N),      v_i(N) = v_i(N1) (N1 / N)^alpha,
//
// b_i the bias against the reference c (the filter's, the low-resolution interpolation's and the r_max
// truncation's: none depends on N, since the filter and the interpolation are linear in E and E[x] does not depend
// on N), v_i the variance over rotations. The pilot renders R rotations of the renderer's settings at two small N
// (N0, N1), each with and without the filter, and R rotations of an unbiased estimate of the reference itself: F = 1,
// no filter, r_max RSM_PILOT_REF_RMAX (> sqrt 2: the disc covers the whole map from any projection in it), N_ref
// samples. It measures:
//   v(N)     the mean over samples of the spread over rotations (the sample variance, unbiased), at N0 and N1;
//   alpha    the fall, log(v(N0) / v(N1)) / log(N1 / N0) (1 for independent samples; the stratified pattern can
//            fall faster), per filter setting;
//   b^2      against the exact reference c at a sparse set of pixels (one every-texel frame gathered at every
//            F_s-th pixel, rsm_pilot_sparse_factor): the mean x-bar over rotations has E[(x-bar - c)^2] = b^2 +
//            Var(x)/R, so b^2 = mean((x-bar - c)^2 - s_x^2/R) (unbiased);
//   mu       the mean of the reference estimate over the covered samples;
// and predicts e(N)^2 = (B + V(N1) (N1/N)^alpha) / mu^2. The reference estimate is itself a model (F = 1, r_max
// RSM_PILOT_REF_RMAX, no filter: bias 0) with its own measured noise, which the choice can take.
#pragma once
#include "passes/rsm.h"

#define RSM_PILOT_ROTATIONS 6u
#define RSM_PILOT_N0 16u
#define RSM_PILOT_N1 64u
#define RSM_PILOT_NREF 32u
#define RSM_PILOT_REF_RMAX 1.5f
// Cost of the filter's two passes in gathered-texel equivalents per cell (2 passes x 25 taps), for the cost model.
#define RSM_FILTER_COST 50.0

// What the pilot measured for one model family: 0 the renderer's settings without the filter, 1 with it, 2 the
// reference estimate (F = 1, r_max RSM_PILOT_REF_RMAX, no filter; its var0 = var1 at N_ref, its alpha family 0's).
typedef struct rsm_pilot_part {
    double var0, var1;     // mean over covered samples of the variance over rotations at N0, N1 (radiance^2)
    double alpha;          // the fall exponent of var, clamped to [0.5, 2]
    double draw_rel_sd;    // relative sd over rotations of one image's mean squared deviation at N1
    double var_rel_sd;     // relative standard error of var1 (from the same per-rotation spread)
    double bias2, bias2_sd; // mean squared bias against the reference over covered samples (0 for family 2) and its sd
} rsm_pilot_part;

typedef struct rsm_pilot {
    uint32_t n0, n1, n_ref, rotations;
    size_t samples;        // covered pixels x 3
    size_t sparse_samples; // the sparse exact pixels x 3
    uint32_t sparse_factor; // F_s
    double mean;           // mu
    bool has_filter;       // part[1] measured (the renderer's filter was on)
    rsm_pilot_part part[3];
    double ms;             // wall time of the pilot (submissions and readbacks)
    uint32_t frames;
} rsm_pilot;

// The statistics from read-back indirect layers (4 floats per pixel, `pixels` pixels, covered where mask != 0):
// u0[k], u1[k] unfiltered at N0, N1 and rotation k; f0[k], f1[k] filtered at the same rotations (NULL: no filter part);
// ref[k] the reference estimate; exact the every-texel values, used where sparse != 0 (a subset of mask). p->n0,
// p->n1, p->n_ref and p->rotations (>= 2) must be set.
void rsm_pilot_stats(const float *const *u0, const float *const *u1, const float *const *f0, const float *const *f1,
                     const float *const *ref, const float *exact, const uint8_t *sparse, size_t pixels, const uint8_t *mask,
                     rsm_pilot *p);
// F_s: the smallest odd factor >= 3 at which the every-texel frame gathers at most 2^26 texel terms (cells x S^2 x
// layers), at most 63.
uint32_t rsm_pilot_sparse_factor(uint32_t width, uint32_t height, uint32_t rsm_size, uint32_t layers);

// The prediction at N samples (N > 0) for family 0, 1 or 2; *sd (optional) its standard error from the pilot's
// own noise (the spread of var1 and bias2 over rotations). NaN when the pilot saw no indirect light (mu = 0).
double rsm_predict_error(const rsm_pilot *p, uint32_t n, int family, double *sd);
// The expected spread of one image's error around the prediction (one rotation is one draw): sd of e, in e's units.
double rsm_predict_draw_sd(const rsm_pilot *p, uint32_t n, int family);

typedef struct rsm_choice {
    uint32_t samples;      // N; 0 = every texel (then no filter, F = 1: the reference itself)
    bool filter;
    uint32_t lowres;       // F
    float r_max;           // 0: the renderer's
    int family;            // 0, 1, 2 as rsm_pilot_part; 3 every texel
    double predicted, predicted_sd, draw_sd;
    bool met;              // predicted + 2 hypot(draw_sd, predicted_sd) <= target
    double cost;           // texel terms per pixel: (N + RSM_FILTER_COST if filtered) / F^2, N at F = 1, S^2 every texel
} rsm_choice;
// The cheapest model whose prediction plus two sd (one image's draw and the prediction's own, combined) is at most target: N from a ladder 16 .. RSM_MAX_SAMPLES
// (16, 24, 32, 48, ..., with 160 and 224) in family 0 or 1 at the renderer's F (lowres), or, when full_res, in family 2
// or every texel at F = 1 (predicted 0: the reference). filter_choice -1: any; 0: no filter (families 0, 2, 3); 1:
// the filter only (family 1). When nothing meets it, the least predicted error (met false). mu = 0 (no indirect
// light): the ladder's first at the renderer's settings, predicted 0. rsm_size: S.
void rsm_choose_model(const rsm_pilot *p, double target, int filter_choice, bool full_res, uint32_t rsm_size, uint32_t lowres,
                      rsm_choice *out);

// Runs the pilot on r (created with store_indirect; its settings are restored after): R rotations at N0 and N1, each
// with and without the filter when r's filter is on, R of the reference estimate and one every-texel frame at F_s. Frames of rsm_record; the
// covered pixels are the G-buffer's (position.w != 0).
bn_result rsm_pilot_run(gpu_context *ctx, rsm_renderer *r, gpu_scene *g, const gpu_environment *env, const render_camera *cam,
                        rsm_pilot *out);
