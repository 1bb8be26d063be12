// Progressive path tracing to a target error (render --method path --target-error E; docs/model-selection.md).
// The target error is docs/metrics.md's: the relative RMS error over the pixels that see geometry against the
// converged image. The path tracer's mean is unbiased, so its expected squared error at pixel sample i is the
// variance of the mean, v_i = s_i^2 / n (the variance layer); the predictor is
//   e_pred = sqrt(mean_i v_i) / mean_i |L_i|        (i over the covered pixels x R, G, B)
// with the image so far standing in for the converged one in the denominator. Samples are added in rounds until
// e_pred <= E or the cap is reached.
#pragma once
#include "passes/path.h"

// A pixel is covered when the ray through its centre hits a triangle of the scene (CPU BVH, src/rt): the mask
// of the target error and of the benchmark's prt.accuracy. *mask gets width*height bytes (0/1, allocated here);
// *covered the count. BN_EFAIL when memory runs out (logged).
bn_result path_coverage_mask(const scene *s, const render_camera *cam, uint8_t **mask, size_t *covered);

// e_pred above over the pixels mask selects (NULL: every pixel). 0 when every variance is 0; +Inf when the
// covered mean is 0 but some variance is not; NaN when no pixel is selected. When sigma is not NULL it gets the
// predictor's own standard error for Gaussian per-sample noise: each v_i is a mean of n - 1 squared deviations,
// Var(v_i) = 2 v_i^2 / (n - 1), so Var(sum v) = 2 sum v_i^2 / (n - 1) and sigma = e_pred * sd(sum v) / (2 sum v).
double path_predicted_error(const image *mean, const float *variance, const uint8_t *mask, uint32_t n, double *sigma);

typedef struct path_target_result {
    uint32_t spp, rounds;
    double predicted;           // e_pred of the final image
    bool capped;                // stopped at the cap with e_pred > target
} path_target_result;

// Adds samples to pt (which may already hold some) in rounds until e_pred <= target or pt->samples reaches
// spp_cap (>= 2). First round: 16 spp (or the cap); then, since e falls as 1/sqrt(n), the samples that the
// current estimate says are needed, n (e_pred / target)^2 x 1.1 (a margin against stopping on an estimate that
// is low by chance), at most 4x the samples so far (an early, noisy estimate is checked again before it is
// trusted) and at most the cap. Each round is logged with --verbose.
bn_result path_trace_to_target(gpu_context *ctx, path_tracer *pt, const uint8_t *mask, double target, uint32_t spp_cap,
                               path_target_result *res);
