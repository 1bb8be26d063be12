// The bake's Monte Carlo noise under a lighting, and the rays per vertex a target needs (issue 12; derivation and
// measurements: docs/model-selection.md "PRT: the bake's noise and the rays per vertex").
//
// A bake's transport T_v of vertex v is an estimate from S stratified rays (prt.h). Its noise is estimated from a
// second bake, the partner, with the same settings but another jitter seed (prt_noise_partner_seed) and S' =
// prt_noise_partner_rays(S) rays (S/4 from 256 rays up, so that it costs a quarter of the bake, not a whole one). The
// two are independent, so with the ray ratio m = S/S' and
//     D_v = (T_v - T'_v) / sqrt(1 + m)        (per coefficient and channel; m = 1 is the old equal-rays partner),
//     x_v = a_v sum_k D_vk U_k                (the two vertex radiances' difference under a lighting U, scaled),
//     E[x_v^2] = (Var R_v(S) + Var R_v(S')) / (1 + m),        R_v = a_v sum_k T_vk U_k,
// exactly, for any lighting. Var R(S') = rho m Var R(S) with rho >= 1 where the S'-grid's strata are unions of the
// S-grid's (prt_strata of powers of two, the ladder's and the default's counts): within each coarse stratum the m
// fine jittered samples are a stratified sample of it, whose variance is at most that of m independent ones
// (= the one coarse sample's / m). So E[x_v^2] = Var R_v(S) (1 + rho m) / (1 + m) >= Var R_v(S): the prediction is
// an upper bound, exact where stratification does not help (rho = 1, the 1/S of independent rays), and at most
// sqrt((1 + m^2) / (1 + m)) = 1.84x high for m = 4 where it helps most (a smooth integrand: 2D jittered variance
// falls as S^-2, rho = m; a visibility edge gives S^-1.5, rho = sqrt(m) = 2, 1.34x). Measured on prt-object
// (test_prt_noise): 1.3x. A partner at equal rays (m = 1) would be exact, at twice the bake's cost; no unbiased
// estimate of a jittered estimator's variance exists from whole bakes at fewer rays without a second pair (the
// coarse partner's variance is itself unknown), so the bound is what a quarter-cost partner gives.
// By linearity the lighting enters only at the end: D is stored once and serves every lighting, order and window.
// The predicted relative RMS noise over the bake vertices and R, G, B is
//     e_noise = sqrt(mean_{v,c} x_vc^2) / mean_{v,c} |R_vc|,
// with the same denominator as prt_select.h's truncation predictor (the lighting `full`), so the two add in
// quadrature: the noise has zero mean and does not correlate with the truncation, E|t + n|^2 = |t|^2 + |n|^2.
// Its own spread: mean x^2 is a mean over V independent vertices (the vertices' rays are hashed independently; the
// three channels of one vertex share its rays, so they are one unit), sd(mean x^2) = sd(q_v) / sqrt(V) / 3 with q_v
// the vertex's sum of its three squares, measured from the q_v themselves; sd(e) = e sd(mean x^2) / (2 mean x^2).
// (The partner's rays do not change this: x_v is still one roughly Gaussian draw per vertex.)
// The prediction is for the bake vertices. A vertex-shaded pixel interpolates three vertices' independent noise with
// barycentric weights w (E sum w^2 = 1/2 for a point uniform in the triangle), so the image's noise is lower, about
// e_noise / sqrt(2): the predictor is conservative there.
#pragma once
#include "prt/prt.h"
#include "prt/prt_select.h"

// The partner's seed: a golden-ratio word xored into the high half (user seeds are 32-bit, so no user seed is a
// partner's). The jitter hashes low ^ high (prt_direction), so the partner's hash input differs in about half of its
// bits (a single flipped bit would leave pcg3d's two rounds correlated jitters: an antithetic pair, whose difference
// over-states the noise).
#define PRT_NOISE_SEED_XOR (0x9E3779B9ull << 32)
static inline uint64_t prt_noise_partner_seed(uint64_t seed) { return seed ^ PRT_NOISE_SEED_XOR; }

// The partner's rays for a bake of S rays: S / PRT_NOISE_PARTNER_DIV, but not below min(S, PRT_NOISE_LADDER_MIN)
// (a 64-ray pilot keeps an equal, exact partner: its e0 is extrapolated by the ladder, and the saving would be small).
#define PRT_NOISE_PARTNER_DIV 4u
uint32_t prt_noise_partner_rays(uint32_t rays);
// D = (a - b) / sqrt(1 + m), m = a's rays / b's, in a's layout ([vertex][k][channel], a's order); b must be of the
// same mesh and channels with an order >= a's and at most a's rays. *out is allocated (caller frees). BN_EINPUT (one line naming `what`) when they do not match.
bn_result prt_noise_delta(const prt_data *a, const prt_data *b, const char *what, float **out);
// e_noise above for the lighting `used` (order <= the bake's), relative to the mean |R| under `full`. NaN without
// vertices or light. *sd (may be NULL): its standard deviation from the spread of the squares.
double prt_noise_error(const prt_data *d, const float *delta, const sh_coeffs *full, const sh_coeffs *used, double *sd);

// The ray ladder of --target-error: 64, 128, ..., 4096 (powers of two). The noise of a stratified estimator falls
// at least as fast as 1/sqrt(S) (jittered stratification never has more variance than independent samples, and its
// advantage grows with S), so a noise e0 measured at S0 rays extrapolates to at most e0 sqrt(S0 / S) at S >= S0.
// How much faster it falls is measured by the pilot (prt_noise_fall): Var R(S) ~ S^-alpha, alpha in [1, 2].
#define PRT_NOISE_LADDER_MIN 64u
#define PRT_NOISE_LADDER_MAX 4096u
// The noise's share of the target: e_noise <= E / 2 (a quarter of E^2) when the rays are chosen; the truncation gets
// what the measured noise leaves, (margin x e_trunc)^2 + e_noise^2 <= E^2 (prt_select.h).
#define PRT_NOISE_SHARE 0.5
// The pilot's rays for the fall (prt_model_rays): its partner at a quarter of the pilot's rays, besides the equal one.
#define PRT_NOISE_FALL_RAYS (PRT_NOISE_LADDER_MIN / PRT_NOISE_PARTNER_DIV)
// The variance's fall exponent alpha (Var R(S) ~ S^-alpha) from a bake at S rays measured twice (prt_noise_error):
// against an equal-rays partner, e_equal^2 = Var R(S) / M^2 exactly, and against a partner at S / m rays, e_coarse^2 =
// (Var R(S) + Var R(S / m)) / ((1 + m) M^2) (the identity above). So Var R(S / m) / Var R(S) = (1 + m) (e_coarse /
// e_equal)^2 - 1 = m^alpha. Clamped to [1, 2]: below 1 is more variance than independent rays (only the estimate's
// own noise gives it), above 2 a smooth integrand's 2D jittered S^-2. 1 (the 1/sqrt(S) bound) when not finite.
// Not a bound: the exponent is measured between S / m and S and used above S; where the variance is a sum of a
// visibility edge's S^-1.5 and a smooth part's S^-2 the local exponent falls towards 1.5 as S grows, so a pilot
// that sees much of the smooth part under-predicts the noise of high rungs (then the step below adds one rung, the
// rung measured in turn: the pick is never taken from the extrapolation). Measured: docs/model-selection.md.
double prt_noise_fall(double e_equal, double e_coarse, double m);
// The smallest rung S >= S0 of the ladder with e0 (S0 / S)^(alpha / 2) <= budget; the top rung when none (*met
// false). alpha = 1 is the 1/sqrt(S) bound; prt_model_rays passes the pilot's prt_noise_fall.
uint32_t prt_noise_rays(double e0, uint32_t s0, double alpha, double budget, bool *met);
// The ladder's step after a bake d at S rays (docs/model-selection.md "The rays"): its noise is measured there, and
// more rays are baked only when they can make the target and nothing else can: the selection sel
// (prt_select_model_noise of d at `target`) did not meet it, the bake's noise e (prt_noise_error under `full`, every
// coefficient) is above the noise's share, and the truncation alone meets what the share leaves
// (prt_select_model at target sqrt(1 - PRT_NOISE_SHARE^2)). The rung is then the next one up (the smallest power of
// two above S), which is baked and measured in turn: not the rung the 1/sqrt(S) bound names from e, since the noise
// falls faster than the bound (test_prt_noise: 0.73x it over 64 -> 256) and the selection may meet E with the noise
// still above its share (polyhaven_apartment at the default target: 2048 rays meet it, the bound from 1024 names
// 4096). Returns that rung, else 0 (keep S); *e gets the noise measured; *met false only when more rays are wanted
// and none are left (S at the top rung: 0 then).
uint32_t prt_noise_step(const prt_data *d, const float *delta, const sh_coeffs *full, double target, bool nonneg,
                        const prt_selection *sel, double *e, bool *met);
